"""The compiled governor cycle (governor.governed_cycle through SpeedGovernor.govern, as the session
runs it) against the plain-Python composition of the governor's public pieces: approach_speeds
per constraint, SpeedGovernor.update (targets and followers), scaled_reference, g ← s g and
ġ ← s ġ + ṡ g, and the force objective's g from objectives.py. In the closed loop (a face on the
path: σ < 1; a stale person: s < 1) at every cycle, and on random inputs that reach every branch
(s* < 1 near the person, kept rows, a given sub-task); and the kernel as plain Python."""

import copy
import json
import subprocess
import sys

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.safety.contact import Contact
from lwa4_posture_control.core.control.controller import unit_direction
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.numerics.pseudo_inverse import pseudo_inverse_into
from lwa4_posture_control.core.safety.governor import (C_ACTIVE, C_AGE, C_DISTANCE, C_FRESH, C_KEY,
                                                       C_PATH_SPEED, C_SELF_MOTION_SPEED, CONSTRAINT_ROWS,
                                                       PAIR_KEY_STRIDE,
                                                       approach_speeds, scaled_reference)
from lwa4_posture_control.core.safety.self_motion_budget import self_motion_speed_scale
from lwa4_posture_control.core.safety.approach_speed import damped_path_speed_scaling
from lwa4_posture_control.core.control.objectives import MinimizeForce
from lwa4_posture_control.core.safety.person import PERSON_FRESH, PERSON_STALE
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.robot.simulator import ArmSimulator

FACE_ON_PATH = (-0.46, -0.22, 0.73)       # test_governor_closed_loop.py: the tip passes at ~4.6 s
FAR_AWAY = (3.0, 0.0, 0.9)
TOLERANCE = dict(rel=1e-11, abs=1e-12)    # the force objective's u is normalised twice differently


def _config(**changes) -> ControllerConfig:
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    return ControllerConfig.from_parameters({**params, "objective": "minimize_force",
                                             "objective_point": "tip", "human_body_region": "face",
                                             **changes})


class Reference:
    """One governor cycle composed in Python from the public pieces, on a copy of the governor
    taken before ``govern`` runs; rows kept from an earlier cycle keep that cycle's a and b."""

    def __init__(self):
        self.kept = {}

    def cycle(self, governor, dt, path_time, status, state, x_prime, x_second, damping,
              table=None, subtask=None, force_objective=None, joint_speed_limit=None):
        governor = copy.deepcopy(governor)
        if subtask is None and force_objective is not None:
            gain, u, u_rate = force_objective
            value, grad, grad_rate = MinimizeForce().evaluate(state, unit_direction(u), u_rate)
            subtask = (value, gain * grad, gain * grad_rate)
        constraints = []
        before = self._rows_before(governor, table, dt)
        sigma_before = governor.path.value - governor.path.rate * dt   # r = v_c − σ_before·a
        for row in range(CONSTRAINT_ROWS if table is not None else 0):
            if table.rows[row, C_ACTIVE] == 0.0:
                continue
            if table.rows[row, C_FRESH] != 0.0:
                contact = Contact(table.contacts[row].copy(), "", "")
                a, b = approach_speeds(np.array(state.J), float(damping.sigma_threshold),
                                       float(damping.lambda_max), contact.jacobian,
                                       contact.direction, x_prime, np.array(subtask[1]))
                rates = _rates(before, _key(contact), a, b, contact.distance)
                self.kept[row] = (contact, a, b, *rates, contact.approach_speed - sigma_before * a)
            constraints.append(self.kept[row])
        joint_speed_scaling = 1.0 if joint_speed_limit is None else damped_path_speed_scaling(
            np.array(state.J), float(damping.sigma_threshold), float(damping.lambda_max),
            np.asarray(x_prime, float), np.asarray(joint_speed_limit[0], float),
            float(joint_speed_limit[1]))
        result = governor.update(dt, path_time, status, constraints, joint_speed_scaling,
                                 _joint_scale(governor, state, damping, x_prime, subtask, table,
                                              joint_speed_limit))
        _, xd, xdd = scaled_reference(result.speed_scaling, result.speed_scaling_rate, None,
                                      x_prime, x_second)
        s, s_rate = result.self_motion_scale, result.self_motion_scale_rate
        if subtask is not None and (s != 1.0 or s_rate != 0.0):
            value, g, g_rate = subtask
            subtask = (value, s * g, s * g_rate + s_rate * g)
        return result, xd, xdd, subtask


    @staticmethod
    def _rows_before(governor, table, dt):
        """[(pair key, a, b, age [s])] of the table's rows as the last governed cycle left them
        (the contacts are this cycle's already), aged by dt; none after a cycle without a table
        (the rows' a are then from before a gap)."""
        if table is None or not governor._constrained:
            return []
        rows = table.rows
        return [(rows[i, C_KEY], rows[i, C_PATH_SPEED], rows[i, C_SELF_MOTION_SPEED], rows[i, C_AGE] + dt,
                 rows[i, C_DISTANCE]) for i in range(rows.shape[0]) if rows[i, C_KEY] != 0.0]


def _joint_scale(governor, state, damping, x_prime, subtask, table, joint_speed_limit):
    """s_q of ``self_motion_speed_scale`` at this cycle's σ (1 without a table or limits)."""
    if table is None or joint_speed_limit is None or subtask is None:
        return 1.0
    J = np.array(state.J)
    n = J.shape[1]
    J_pinv, A_inv, N = np.empty((n, 3)), np.empty((3, 3)), np.empty((n, n))
    pseudo_inverse_into(J, float(damping.sigma_threshold), float(damping.lambda_max), J_pinv, A_inv, N)
    velocity_limit, fraction = joint_speed_limit
    return self_motion_speed_scale(J_pinv, N, governor.path.value, np.asarray(x_prime, float),
                                   np.array(subtask[1], float), np.asarray(velocity_limit, float),
                                   float(fraction))


def _key(contact):
    return 1.0 + contact.link_index * PAIR_KEY_STRIDE + contact.body_index


def _rates(before, pair, a, b, distance):
    """(ȧ, ḃ [m/s²], −ḋ [m/s]) of ``pair``: the differences to its youngest values before over
    that age; 0 if new."""
    ages = [(age, a_before, b_before, d_before) for other, a_before, b_before, age, d_before in before
            if other == pair and age > 0.0]
    if not ages:
        return 0.0, 0.0, 0.0
    age, a_before, b_before, d_before = min(ages, key=lambda item: item[0])
    return (a - a_before) / age, (b - b_before) / age, (d_before - distance) / age


def _assert_same(expected, got):
    (cycle, xd, xdd, subtask), (want, want_xd, want_xdd, want_subtask) = got, expected
    for field in ("speed_scaling", "speed_scaling_rate", "path_time", "self_motion_scale",
                  "self_motion_scale_rate", "target", "predicted_approach_speed", "speed_budget"):
        value, wanted = getattr(cycle, field), getattr(want, field)
        assert (np.isnan(value) and np.isnan(wanted)) or value == pytest.approx(wanted, **TOLERANCE), field
    assert cycle.reason == want.reason
    assert xd == pytest.approx(want_xd, **TOLERANCE) and xdd == pytest.approx(want_xdd, **TOLERANCE)
    if want_subtask is None or subtask is None:   # unscaled force objective: the controller's own g
        assert want_subtask is None or (subtask is None and cycle.self_motion_scale == 1.0
                                        and cycle.self_motion_scale_rate == 0.0)
        return
    assert subtask[0] == pytest.approx(want_subtask[0], **TOLERANCE)
    for got_part, want_part in zip(subtask[1:], want_subtask[1:]):
        assert np.allclose(got_part, want_part, rtol=1e-11, atol=1e-12)


def _checked_run(model, config, duration, human_at):
    """1 kHz closed loop in which every ``govern`` call is compared with ``Reference``; returns
    the reasons, σ and s per cycle."""
    session, sim = ControlSession(model, config), ArmSimulator(model, np.array(PAPER_Q0))
    governor, reference = session.governor, Reference()
    govern = governor.govern

    def checked(*args, **kwargs):
        expected = reference.cycle(governor, *args, **kwargs)
        got = govern(*args, **kwargs)
        _assert_same(expected, got)
        return got

    governor.govern = checked
    rows = []
    for k in range(int(round(duration * 1000))):
        human = human_at(k / 1000.0)
        step = session.step(sim.q, sim.qd, k / 1000.0, human=None if human is None else np.array(human))
        rows.append((step.governor.reason, step.speed_scaling, step.governor.self_motion_scale))
        sim.step(step.output.tau, 1e-3)
    reasons, sigma, s = zip(*rows)
    return reasons, np.array(sigma), np.array(s)


def test_the_compiled_cycle_is_the_python_composition_in_the_closed_loop_past_a_face(model):
    reasons, sigma, _ = _checked_run(model, _config(), 5.2, lambda t: FACE_ON_PATH)
    assert "iso_ts_15066" in reasons and sigma.min() < 0.9       # it limited the path


def test_the_compiled_cycle_is_the_python_composition_with_a_stale_person(model):
    config = _config()
    reasons, _, s = _checked_run(model, config, 2.6, lambda t: FAR_AWAY if t < 2.0 else None)
    assert "stale" in reasons and s.min() < 0.5                  # g and ġ scaled, kernel's own g


def test_the_compiled_cycle_is_the_python_composition_on_random_inputs(model):
    """Every branch: rows fresh and kept, s* < 1 (large g), σ and s moving, a given sub-task and
    the kernel's force objective, the person fresh, stale and absent."""
    rng = np.random.default_rng(9)
    session = ControlSession(model, _config(pfl_distance=2.0))
    q0 = np.array(PAPER_Q0)
    step = session.step(q0, np.zeros(7), 0.0, human=np.array(FACE_ON_PATH))
    governor, reference = session.governor, Reference()
    checked = joint_capped = path_capped = 0
    for k in range(1, 400):
        state = model.state(q0 + rng.normal(scale=0.2, size=7), rng.normal(scale=0.3, size=7))
        contact = session.contact_monitor.evaluate(state, session.person.current(0.0)[0])
        status = (PERSON_FRESH, PERSON_FRESH, PERSON_STALE, "none")[k % 4]
        table = session._governor_constraints(state, contact) if k % 4 < 2 else None
        governor.path.value, governor.path.rate = rng.uniform(0, 1), rng.uniform(-5, 5)
        governor.self_motion.value, governor.self_motion.rate = rng.uniform(0, 1), rng.uniform(-5, 5)
        x_prime, x_second = rng.normal(scale=0.3, size=3), rng.normal(scale=0.5, size=3)
        u, u_rate = unit_direction(rng.normal(size=3)), rng.normal(scale=0.2, size=3)
        if k % 3 == 0:
            subtask, force_objective = None, (rng.choice((-2.0, 2.0)), u, u_rate)
        else:
            g = rng.normal(scale=(0.05, 3.0)[k % 2], size=7)        # large g: b > V, s* < 1
            subtask, force_objective = (rng.normal(), g, rng.normal(size=7)), None
        # σ ≤ σ_q and s ≤ s_q now and then (x′ of 0.3 m/s per axis passes the LWA4D's joint limits)
        speed_limit = (session.model.limits.velocity, 0.9) if k % 2 else None
        args = (1e-3, 0.5, status, state, x_prime, x_second, session.controller.damping, table,
                subtask, force_objective, speed_limit)
        expected = reference.cycle(governor, *args)
        got = governor.govern(*args)
        _assert_same(expected, got)
        checked += got[0].reason == "iso_ts_15066" and got[0].target < 1.0
        joint_capped += _joint_scale(governor, state, session.controller.damping, x_prime,
                                     subtask, table, speed_limit) < 1.0
        path_capped += speed_limit is not None and damped_path_speed_scaling(
            np.array(state.J), float(session.controller.damping.sigma_threshold),
            float(session.controller.damping.lambda_max), x_prime, speed_limit[0], 0.9) < 1.0
    assert checked > 50 and joint_capped > 20 and path_capped > 20 and step.governor is not None


# one governed cycle near the person, printed whole: compiled and as plain Python must agree
CYCLE = """
import json
import numpy as np
from lwa4_posture_control.core.numerics import jit
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.control.session import ControlSession
model = ArmModel()
session = ControlSession(model, ControllerConfig.from_parameters(
    {"speed_governor": "iso_ts_15066", "pfl_distance": 2.0, "human_body_region": "face"}))
q = np.array(PAPER_Q0) + 0.1
step = session.step(q, np.linspace(-0.3, 0.4, 7), 0.0, human=np.array((-0.4, -0.3, 0.7)))
numbers = []
for k, g in enumerate((None, np.linspace(-2.0, 3.0, 7))):
    state = model.state(q + 0.01 * k, np.linspace(-0.3, 0.4, 7))
    contact = session.contact_monitor.evaluate(state, session.person.current(0.0)[0])
    table = session._governor_constraints(state, contact)
    session.governor.self_motion.value, session.governor.path.rate = 0.7, -2.0
    cycle, xd, xdd, subtask = session.governor.govern(
        1e-3, 0.3, "fresh", state, np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.1, -0.2]),
        session.controller.damping, table, None if g is None else (0.5, g, g * 0.1),
        (2.0, np.array([0.0, 1.0, 0.0]), np.array([0.1, 0.0, 0.0])) if g is None else None)
    numbers += [cycle.speed_scaling, cycle.speed_scaling_rate, cycle.self_motion_scale,
                cycle.self_motion_scale_rate, cycle.target, cycle.predicted_approach_speed,
                cycle.speed_budget, *xd, *xdd, *table.rows.ravel(), *subtask[1], *subtask[2]]
print(json.dumps({"compiled": jit.COMPILED, "numbers": numbers}))
"""


def test_the_governor_kernel_as_plain_python_gives_the_compiled_numbers():
    def run(prelude):
        done = subprocess.run([sys.executable, "-c", prelude + CYCLE], capture_output=True,
                              text=True, check=True, timeout=300)
        return json.loads(done.stdout.splitlines()[-1])

    compiled = run("")
    plain = run("import sys; sys.modules['numba'] = None  # as if numba were not installed\n")
    assert plain["compiled"] is False
    a, b = np.array(compiled["numbers"]), np.array(plain["numbers"])
    assert a.shape == b.shape and np.all(np.isfinite(a))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
