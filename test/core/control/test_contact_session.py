"""ControlSession with a person (core/control/session.py, core/safety/person.py): the contact appears with a
person, the input is validated and goes stale after human_timeout, both inputs combine, a
restart forgets the person, and the contact objective never produces a NaN torque."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.safety.contact import BodyPoints
from lwa4_posture_control.core.safety.person import (NO_PERSON, PERSON_FRESH, PERSON_STALE,
                                                     PersonInput)
from lwa4_posture_control.core.control.session import ControlSession

PERSON = np.array([0.0, -0.5, 0.6])


@pytest.fixture()
def session(model):
    return ControlSession(model, ControllerConfig.from_parameters({"human_timeout": 0.5}))


def test_no_person_no_contact_then_fresh_then_stale(session, q0):
    zero = np.zeros(7)
    step = session.step(q0, zero, 0.0)
    assert step.contact is None and step.person == NO_PERSON
    step = session.step(q0, zero, 0.1, human=PERSON)
    assert step.person == PERSON_FRESH and step.contact.region == "chest"
    assert step.contact.body_centre == pytest.approx(PERSON)
    assert session.step(q0, zero, 0.6).person == PERSON_FRESH           # 0.5 s old: still fresh
    step = session.step(q0, zero, 0.61)
    assert step.contact is None and step.person == PERSON_STALE
    step = session.step(q0, zero, 0.7, body_points=np.array([PERSON, PERSON + 0.1, PERSON + 0.2,
                                                             PERSON + 0.3]))
    assert step.body_points.accepted and step.person == PERSON_FRESH
    assert step.contact.region in ("skull_forehead", "chest", "hands_fingers")


def test_bad_person_input_is_reported_and_ignored(session, q0):
    zero = np.zeros(7)
    good = session.step(q0, zero, 0.0, human=PERSON).contact
    step = session.step(q0, zero, 0.01, human=[np.nan, 0.0, 0.0])
    assert not step.human.accepted
    assert step.contact.body_centre == pytest.approx(good.body_centre)   # the last valid one
    step = session.step(q0, zero, 0.02, human=[5e3, 0.0, 0.0])
    assert not step.human.accepted
    step = session.step(q0, zero, 0.03, body_points=np.zeros((3, 3)))    # 4 regions configured
    assert not step.body_points.accepted and "3 body points but body_point_regions has 4" in step.body_points.reason
    step = session.step(q0, zero, 0.04, body_points=np.full((4, 3), np.inf))
    assert not step.body_points.accepted and "finite" in step.body_points.reason
    step = session.step(q0, zero, 0.05, body_points=np.zeros((4, 2)))
    assert not step.body_points.accepted and "N×3" in step.body_points.reason
    step = session.step(q0, zero, 0.06, body_points=BodyPoints.single(PERSON, 0.1, "nose"))
    assert not step.body_points.accepted and "unknown body region 'nose'" in step.body_points.reason
    assert session.person.rejected == {"point": 2, "body_points": 4}
    assert step.contact.body_centre == pytest.approx(good.body_centre)


def test_both_inputs_together_and_the_closest_wins(model, q0):
    person = PersonInput(0.5, "chest", 0.15, ("face",), (0.05,))
    person.offer_point(PERSON, 0.0)
    far = np.array([[2.0, 2.0, 2.0]])
    assert person.offer_body_points(far, 0.0).accepted
    points, status = person.current(0.1)
    assert status == PERSON_FRESH and len(points) == 2 and points.regions == ("chest", "face")
    assert person.current(0.2)[0] is points                # concatenated once, not per cycle
    session = ControlSession(model, ControllerConfig.from_parameters({
        "body_point_regions": ["face"], "body_point_radii": [0.05]}))
    step = session.step(q0, np.zeros(7), 0.0, human=PERSON, body_points=far)
    assert step.contact.region == "chest" and step.contact.body_index == 0
    near = BodyPoints.single(model.tip_position(q0) + [0.1, 0.0, 0.0], 0.02, "face")
    step = session.step(q0, np.zeros(7), 0.001, human=PERSON, body_points=near)
    assert step.contact.region == "face" and step.contact.link_name in ("arm_7_link", "arm_6_link")


def test_a_restart_forgets_the_person(session, q0):
    session.step(q0, np.zeros(7), 5.0, human=PERSON)
    step = session.step(q0, np.zeros(7), 1.0)              # time went back: a new episode
    assert step.restarted and step.contact is None and step.person == NO_PERSON


@pytest.mark.parametrize("objective", ["minimize_force", "maximize_force", "minimize_effective_mass", "none"])
def test_contact_objective_gives_finite_torques_even_when_m_R_is_infinite(model, objective):
    """q = 0 and the person beside link 1: p_c cannot move along u_c (m_R = ∞)."""
    config = ControllerConfig.from_parameters({"objective": objective, "objective_point": "contact"})
    session = ControlSession(model, config)
    for k in range(5):
        step = session.step(np.zeros(7), np.zeros(7), k * 1e-3, human=[0.3, 0.0, 0.05])
        assert step.contact.link_name == "arm_1_link" and np.isinf(step.contact.reflected_mass)
        assert np.all(np.isfinite(step.output.tau)) and np.isfinite(step.output.objective)


def test_contact_objective_without_a_person_is_pure_tracking(model, q0):
    config = ControllerConfig.from_parameters({"objective_point": "contact"})
    session = ControlSession(model, config)
    step = session.step(q0, np.full(7, 0.1), 0.0)
    assert step.contact is None and not step.output.subtask_vector.any()   # q0: no limit is near


def test_runtime_parameters_apply_at_once_and_keep_the_person(model, q0, tmp_path):
    session = ControlSession(model, ControllerConfig.from_parameters({}))
    zero = np.zeros(7)
    assert session.step(q0, zero, 0.0, human=PERSON).contact.region == "chest"
    session.config = ControllerConfig.from_parameters({"human_body_region": "face", "human_radius": 0.1,
                                                       "human_timeout": 2.0})
    step = session.step(q0, zero, 0.9)                   # no new message: kept, and fresh for 2 s
    assert step.person == PERSON_FRESH and step.contact.region == "chest"
    step = session.step(q0, zero, 1.0, human=PERSON)     # the next message takes the new region
    assert step.contact.region == "face" and step.contact.body_centre == pytest.approx(PERSON)
    # another body model file: the person stays known (stale, not "none", once old)
    own = tmp_path / "body.yaml"
    own.write_text("regions:\n  - {name: face, max_force: 65, transient_factor: 1, stiffness: 75, mass: 4.4}\n"
                   "  - {name: chest, max_force: 100, transient_factor: 1, stiffness: 25, mass: 40}\n")
    session.config = ControllerConfig.from_parameters({"body_model_file": str(own), "human_body_region": "face",
                                                       "body_point_regions": ["chest"], "body_point_radii": [0.1]})
    step = session.step(q0, zero, 1.1, human=PERSON)
    assert session.body_model.names == ("face", "chest") and step.contact.region_index == 0
    assert session.step(q0, zero, 5.0).person == PERSON_STALE


def test_person_offered_between_cycles_gives_the_steps_of_person_offered_in_them(model, q0):
    """offer_person (a node's person callback between two cycles) against passing the same
    inputs to the next step: the same contact, torques and direction at every later cycle
    (while the person is fresh the 1 ms earlier offer time does not matter); before the first
    step it declines; a refused input is reported the same way."""
    config = ControllerConfig.from_parameters({"human_timeout": 0.5, "objective_point": "contact"})
    ahead, inside = ControlSession(model, config), ControlSession(model, config)
    assert ahead.offer_person(human=PERSON) is None          # no state yet: step takes it
    rng = np.random.default_rng(3)
    q, qd = q0.copy(), np.zeros(7)
    body = np.array([PERSON, PERSON + 0.1, PERSON + 0.2, PERSON + 0.3])
    inputs = {3: (PERSON, None), 10: (None, body), 20: (PERSON + 0.05, body + 0.02),
              30: ([np.nan, 0.0, 0.0], None)}
    for k in range(40):
        t = 0.001 * k
        q = q + 0.001 * rng.normal(size=7) * 0.1
        human, points = inputs.get(k, (None, None))
        if human is not None or points is not None:
            checks = ahead.offer_person(human=human, body_points=points)
            a = ahead.step(q, qd, t)
            b = inside.step(q, qd, t, human=human, body_points=points)
            assert [c is not None and c.accepted for c in checks] == [
                c is not None and c.accepted for c in (b.human, b.body_points)], k
        else:
            a, b = ahead.step(q, qd, t), inside.step(q, qd, t)
        assert np.array_equal(a.output.tau, b.output.tau), k
        assert np.array_equal(a.output.u, b.output.u), k
        assert (a.contact is None) == (b.contact is None), k
        if a.contact is not None:
            assert np.array_equal(a.contact.values, b.contact.values), k
    assert a.contact is not None


def test_runtime_gains_and_pfl_distance_reach_the_controlled_prediction(model, q0):
    """A gain change (the node sets the controller's gains, then the config) re-prices κ at
    once; a pfl_distance change builds a new monitor, which carries the new gains too."""
    session = ControlSession(model, ControllerConfig.from_parameters({}))
    zero = np.zeros(7)
    session.step(q0, zero, 0.0, human=PERSON)
    assert session.contact_monitor.controlled.kp == 400.0
    stiffer = ControllerConfig.from_parameters({"kp": 900.0, "kv": 60.0})
    session.controller.set_gains(stiffer.gains)
    session.config = stiffer
    monitor = session.contact_monitor
    session.step(q0, zero, 0.001)
    assert session.contact_monitor is monitor
    assert (monitor.controlled.kp, monitor.controlled.kv, monitor.controlled.distance) == (900.0, 60.0, 0.3)
    farther = ControllerConfig.from_parameters({"kp": 900.0, "kv": 60.0, "pfl_distance": 0.5})
    session.config = farther
    step = session.step(q0, zero, 0.002)
    controlled = session.contact_monitor.controlled
    assert session.contact_monitor is not monitor and step.person == PERSON_FRESH
    assert (controlled.kp, controlled.kv, controlled.distance) == (900.0, 60.0, 0.5)
