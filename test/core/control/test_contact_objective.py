"""Objectives at the contact point (core/control/contact_objective.py): gradients against finite
differences with the point held in its link, their rates against finite differences along the
motion (the force objectives' closed form with the point held in its link, the effective
mass's with the closest point found anew, as it slides over the link), the blend over a switch
of the closest pair against the same run without it, and ``objective_point: tip`` bit for bit."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.control.contact_objective import (REFLECTED_MASS_CAP,
                                                                 ContactSubtask,
                                                                 contact_objective_terms)
from lwa4_posture_control.core.control.objectives import make_objective
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.errors import InvalidInput

H = 1e-6


@pytest.fixture(scope="module")
def monitor(model):
    return ContactMonitor(model, load_body_model())


def _scenes(model, count=4, seed=2):
    """(q, q̇, person) with the person 0.1–0.4 m from a random point of the arm."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(0.5 * model.limits.lower, 0.5 * model.limits.upper)
        joints = model.joint_placements(q)
        anchor = joints[rng.integers(2, 7)]
        direction = rng.normal(size=3)
        person = anchor + direction / np.linalg.norm(direction) * rng.uniform(0.15, 0.4)
        yield q, rng.uniform(-0.3, 0.3, 7), BodyPoints.single(person, 0.05, "hands_fingers")


def _measure(model, monitor, objective, q, link_joint, local, u):
    """f at q for the point ``local`` fixed in joint ``link_joint``'s frame, u fixed:
    u J_c J_cᵀ u, or the saturated m_R, cap·tanh(m_R/cap), m_R = 1/(u J_c M⁻¹ J_cᵀ u) with M⁻¹
    from Pinocchio directly."""
    J = monitor.point_jacobian(q, link_joint, local)[1]
    w = J.T @ u
    if objective == "minimize_effective_mass":
        M_inv = pin.computeMinverse(model.model, model.model.createData(), q)
        M_inv = np.triu(M_inv) + np.triu(M_inv, 1).T
        with np.errstate(divide="ignore"):   # w = 0 (a point no joint moves): m_R = ∞, f = cap
            return REFLECTED_MASS_CAP * np.tanh(1.0 / (w @ M_inv @ w) / REFLECTED_MASS_CAP)
    return w @ w


@pytest.mark.parametrize("name", ["minimize_force", "maximize_force", "minimize_effective_mass"])
def test_contact_gradient_against_finite_differences(model, monitor, name):
    objective = make_objective(name)
    for q, qd, person in _scenes(model):
        c = monitor.evaluate(model.state(q, qd), person)
        value, grad, _ = contact_objective_terms(objective, model.state(q, qd), c, monitor)
        f = lambda qq: _measure(model, monitor, name, qq, c.joint_id, c.local_point, c.direction)
        if name == "minimize_effective_mass":
            m_R = c.reflected_mass
            assert value == pytest.approx(REFLECTED_MASS_CAP * np.tanh(m_R / REFLECTED_MASS_CAP), rel=1e-10)
            assert np.all(np.isfinite(grad)) and (m_R < 10 * REFLECTED_MASS_CAP or np.abs(grad).max() < 1e-6)
        assert value == pytest.approx(f(q), rel=1e-10)
        fd = np.array([(f(q + H * e) - f(q - H * e)) / (2 * H) for e in np.eye(7)])
        assert grad == pytest.approx(fd, rel=1e-5, abs=1e-7 * max(1.0, abs(value)))
        assert np.all(grad[c.joint_id:] == 0.0) or name == "minimize_effective_mass"


def test_force_gradient_rate_against_finite_differences_along_the_motion(model, monitor):
    """The force objectives' closed-form ġ: ∇f at q ± hq̇ for the same link point, u_c toward
    the (resting) person from there."""
    objective = make_objective("minimize_force")
    for q, qd, person in _scenes(model, seed=9):
        state = model.state(q, qd)
        c = monitor.evaluate(state, person)
        _, grad, grad_rate = contact_objective_terms(objective, state, c, monitor)
        moved = []
        for sign in (1.0, -1.0):
            s = model.state(q + sign * H * qd, qd)
            moved.append(contact_objective_terms(
                objective, s, monitor.evaluate_at(s, c.link_index, c.local_point, person, 0), monitor)[1])
        fd = (moved[0] - moved[1]) / (2 * H)
        assert grad_rate == pytest.approx(fd, rel=1e-4, abs=1e-6 * max(1.0, np.abs(grad).max()))


def test_effective_mass_gradient_rate_follows_the_sliding_contact_point(model, monitor):
    """ġ of ``minimize_effective_mass`` is the rate of the ∇f applied each cycle: at q ± hq̇
    the closest pair is evaluated anew (``evaluate`` + ``pair_contact``, a full distance query),
    so its point slides over the link. The rate at a point held in its link differs from it
    (checked too): following that one made the self-motion run away (see
    test_contact_objective_closed_loop.py)."""
    objective = make_objective("minimize_effective_mass")
    held_point_differs = 0
    for q, qd, person in _scenes(model, seed=9):
        state = model.state(q, qd)
        c = monitor.evaluate(state, person)
        _, grad, grad_rate = contact_objective_terms(objective, state, c, monitor)
        sliding, held = [], []
        for sign in (1.0, -1.0):
            s = model.state(q + sign * H * qd, qd)
            monitor.evaluate(s, person)
            sliding.append(contact_objective_terms(
                objective, s, monitor.pair_contact(s, c.link_index, c.body_index), monitor)[1])
            held.append(contact_objective_terms(
                objective, s, monitor.evaluate_at(s, c.link_index, c.local_point, person, 0), monitor)[1])
        fd = (sliding[0] - sliding[1]) / (2 * H)
        tolerance = 1e-6 * max(1.0, np.abs(grad).max())
        assert grad_rate == pytest.approx(fd, rel=1e-4, abs=tolerance)
        held_fd = (held[0] - held[1]) / (2 * H)
        held_point_differs += np.abs(held_fd - fd).max() > 1e-2 * np.abs(fd).max() + tolerance
    assert held_point_differs >= 2    # the scenes are ones where the sliding matters


def test_pair_point_jacobian_is_the_pair_contact_there_and_leaves_the_cycle_alone(model, monitor):
    """``pair_point_jacobian(q, link, body)`` (the finite difference's closest point at another
    posture) equals p_c and J_c of ``evaluate`` + ``pair_contact`` at that posture, and a call
    between ``evaluate`` and ``pair_contact`` of the cycle changes nothing of the latter."""
    for q, qd, person in _scenes(model, seed=5):
        state = model.state(q, qd)
        c = monitor.evaluate(state, person)
        other_q = q + 0.01 * qd
        p, J = monitor.pair_point_jacobian(other_q, c.link_index, c.body_index)
        assert np.array_equal(monitor.pair_contact(state, c.link_index, c.body_index).packed, c.packed)
        moved = model.state(other_q, qd)
        monitor.evaluate(moved, person)
        there = monitor.pair_contact(moved, c.link_index, c.body_index)
        assert p == pytest.approx(there.contact_point, abs=1e-12)
        assert J == pytest.approx(there.jacobian, abs=1e-12)


def test_none_at_the_contact_point_is_zero(model, monitor, q0):
    state = model.state(q0, np.full(7, 0.1))
    c = monitor.evaluate(state, BodyPoints.single([0.0, -0.5, 0.6], 0.05, "face"))
    value, grad, rate = contact_objective_terms(make_objective("none"), state, c, monitor)
    assert value == 0.0 and not grad.any() and not rate.any()


def _person_sweeping_along_the_forearm(model, q0, t, duration):
    """A hand 0.18 m beside the arm, moving from before the elbow to past the wrist, so the
    closest link switches (arm_3 → arm_4 → arm_5 → arm_6)."""
    joints = model.joint_placements(q0)
    elbow, wrist = joints[3], joints[5]
    a = -0.4 + 1.8 * t / duration
    return elbow + a * (wrist - elbow) + np.array([0.0, 0.18, 0.0])


def _closed_loop(model, q0, blend_time, steps=2000):
    config = ControllerConfig.from_parameters({"objective_point": "contact",
                                               "contact_blend_time": blend_time})
    session = ControlSession(model, config)
    sim = ArmSimulator(model, q0)
    taus, links = [], []
    for k in range(steps):
        t = k * 1e-3
        step = session.step(sim.q, sim.qd, t, human=_person_sweeping_along_the_forearm(model, q0, t, steps * 1e-3))
        taus.append(step.output.tau.copy())
        links.append(session.contact_subtask.pair[0])       # the link the objective follows
        sim.step(step.output.tau, 1e-3)
    increments = np.linalg.norm(np.diff(np.array(taus), axis=0), axis=1)
    return increments, np.nonzero(np.diff(links))[0] + 1, session


def test_a_switch_of_the_closest_link_makes_no_torque_jump(model, q0):
    """With the blend the torque step across a switch stays within twice the largest step of
    the rest of the run; without it (blend 0) the switch makes a step 10× larger than that."""
    blended, switches, session = _closed_loop(model, q0, 0.1)
    assert len(switches) >= 2 and session.contact_subtask.switches == len(switches)
    near = np.zeros(blended.size, dtype=bool)
    for k in switches:
        near[k - 2:k + 150] = True
    near[:20] = True       # the first cycles: g starts from the rest posture
    elsewhere = blended[~near].max()
    print("torque step: blended near switches", blended[near][20:].max(), "elsewhere", elsewhere)
    assert blended[near][20:].max() <= 2.0 * elsewhere
    abrupt, abrupt_switches, _ = _closed_loop(model, q0, 0.0)
    assert np.array_equal(abrupt_switches, switches)
    at_switch = max(abrupt[k - 1:k + 2].max() for k in switches)
    print("torque step at a switch without the blend", at_switch)
    assert at_switch >= 10.0 * elsewhere


def test_blend_keeps_g_continuous_and_its_rate_consistent():
    """Synthetic switch: g jumps from a to b; the blended g is continuous, its ġ matches the
    finite difference of the blended g, and after the blend time it is exactly b."""
    class Fixed:
        ascend = True
        kernel_objective = 0

    class Gone:     # the old pair no longer exists: the objective switches at once
        def pair_contact(self, *args):
            raise InvalidInput("no collision pair")

    subtask = ContactSubtask(Fixed(), 1.0, 0.1, monitor=Gone())
    a, b = np.array([1.0, -2.0, 0.5]), np.array([-1.0, 0.0, 2.0])
    subtask._key, subtask._last = ("old",), (a, np.zeros(3))
    import lwa4_posture_control.core.control.contact_objective as co
    original = co.contact_objective_terms
    co.contact_objective_terms = lambda objective, state, contact, monitor: (0.0, b, np.zeros(3))
    try:
        class State:
            q = np.zeros(3)

        class Pair:
            link_index, body_index = 1, 0
        times = np.arange(0.0, 0.12, 1e-4)
        gs, rates = zip(*[subtask.subtask(State(), Pair(), t)[1:] for t in times])
    finally:
        co.contact_objective_terms = original
    gs, rates = np.array(gs), np.array(rates)
    # no jump: a step is at most max ẇ·|b − a|·dt = (1.5/T)·|b − a|·dt
    assert np.abs(np.diff(gs, axis=0)).max() <= 1.5 / 0.1 * np.abs(b - a).max() * 1e-4 * (1 + 1e-9)
    fd = (gs[2:] - gs[:-2]) / (2e-4)
    # ġ is continuous but g̈ jumps where the blend starts and ends (ẅ = ±6/T²): there the
    # central difference itself is off by up to ½|ẅ||b − a|dt, so those two samples are left out
    inner = np.abs(times[1:-1] - 0.1) > 1.5e-4
    assert rates[1:-1][inner] == pytest.approx(fd[inner], abs=1e-4)
    assert np.array_equal(gs[-1], b) and subtask.switches == 1


def test_tip_objective_point_is_bit_for_bit_without_the_monitor(model, q0):
    """objective_point tip: the monitor runs beside the controller and changes no torque."""
    config = ControllerConfig.from_parameters({})
    with_monitor, without = ControlSession(model, config), ControlSession(model, config)
    without.contact_monitor.evaluate = lambda state, points: None
    sims = ArmSimulator(model, q0), ArmSimulator(model, q0)
    person = np.array([0.0, -0.5, 0.6])
    for k in range(300):
        steps = [s.step(sim.q, sim.qd, k * 1e-3, human=person) for s, sim in zip((with_monitor, without), sims)]
        assert steps[0].contact is not None and steps[1].contact is None
        assert np.array_equal(steps[0].output.values, steps[1].output.values)
        for step, sim in zip(steps, sims):
            sim.step(step.output.tau, 1e-3)
