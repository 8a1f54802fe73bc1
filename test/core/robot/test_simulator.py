"""ArmSimulator: energy, agreement with Pinocchio's ABA, determinism, brakes, clamping."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.robot.simulator import ArmSimulator, physics_substeps
from lwa4_posture_control.errors import InvalidInput


HANGING = np.array([0.0, np.pi, 0.0, 0.4, 0.3, 0.3, 0.0])   # arm hanging down, elbow/wrist swung out


def test_energy_is_conserved_with_zero_torque_and_no_friction(model):
    """A free 3 s swing of the hanging arm (gravity only): RK4 at 1 ms conserves energy."""
    sim = ArmSimulator(model, HANGING, dt=1e-3)
    e0 = sim.energy()
    drift, kinetic_peak = 0.0, 0.0
    data = model.model.createData()
    for _ in range(3000):
        sim.step(np.zeros(7))
        drift = max(drift, abs(sim.energy() - e0))
        kinetic_peak = max(kinetic_peak, 0.5 * sim.qd @ pin.crba(model.model, data, sim.q) @ sim.qd)
    print(f"energy drift over 3 s of free motion: {drift:.3e} J (peak kinetic energy {kinetic_peak:.3f} J)")
    assert kinetic_peak > 0.1           # it really moved
    assert drift < 1e-6 * kinetic_peak


def test_friction_dissipates_energy(model, q0):
    sim = ArmSimulator(model, HANGING, dt=1e-3, friction=0.1)
    energies = []
    for _ in range(1000):
        sim.step(np.zeros(7))
        energies.append(sim.energy())
    assert energies[-1] < energies[0]
    assert np.all(np.diff(energies) <= 1e-9)


def test_matches_fine_step_integration_of_pinocchio_aba(model, q0):
    """The simulator at 1 ms against an explicit midpoint integration of pin.aba at 10 µs."""
    data = model.model.createData()
    tau = model.gravity_torque(q0) + np.array([1.0, -2.0, 0.5, 1.0, 0.2, -0.1, 0.05])
    sim = ArmSimulator(model, q0, dt=1e-3)
    sim.step(tau, 0.2)
    q, qd, h = np.array(q0), np.zeros(7), 1e-5
    for _ in range(20000):
        a = pin.aba(model.model, data, q, qd, tau)
        qm, vm = q + 0.5 * h * qd, qd + 0.5 * h * a
        q, qd = q + h * vm, qd + h * pin.aba(model.model, data, qm, vm, tau)
    assert np.allclose(sim.q, q, atol=1e-8) and np.allclose(sim.qd, qd, atol=1e-7)
    assert np.isclose(sim.t, 0.2)


def test_deterministic(model, q0):
    runs = []
    for _ in range(2):
        sim = ArmSimulator(model, q0)
        for k in range(100):
            sim.step(np.sin(0.1 * k) * np.ones(7), 1e-3)
        runs.append(sim.q.copy())
    assert np.array_equal(runs[0], runs[1])


def test_brake_holds_and_release_resumes(model, q0):
    sim = ArmSimulator(model, q0)
    sim.step(np.zeros(7), 0.1)
    held = sim.q.copy()
    sim.brake()
    sim.step(np.zeros(7), 0.1)
    assert np.array_equal(sim.q, held) and np.all(sim.qd == 0.0)
    sim.release()
    sim.step(np.zeros(7), 0.01)
    assert not np.array_equal(sim.q, held)


def test_effort_clamping_and_limit_counting(model, q0):
    sim = ArmSimulator(model, q0)
    sim.step(np.full(7, 1e4), 0.5)
    assert np.allclose(np.abs(sim.tau_applied), model.limits.effort)
    assert sim.violations.effort_clamped == 1
    assert sim.violations.velocity > 0


@pytest.mark.parametrize("tau", [np.full(7, np.nan), np.zeros(3)])
def test_bad_torque_never_reaches_the_dynamics(model, q0, tau):
    sim = ArmSimulator(model, q0)
    with pytest.raises(InvalidInput):
        sim.step(tau)
    assert np.array_equal(sim.q, q0) and sim.t == 0.0


def test_friction_beyond_the_stable_step_is_refused(model, q0):
    with pytest.raises(InvalidInput, match="arm_7_joint"):
        ArmSimulator(model, q0, dt=1e-3, friction=2.0)


def test_duration_must_be_whole_steps(model, q0):
    with pytest.raises(InvalidInput, match="whole number"):
        ArmSimulator(model, q0, dt=1e-3).step(np.zeros(7), 0.0015)


def test_physics_substeps_accepts_whole_multiples_only():
    """One rule for sim_arm, the experiment runner and the simulator's callers."""
    assert physics_substeps(0.001, 0.001) == 1
    assert physics_substeps(0.01, 0.001) == 10
    assert physics_substeps(1.0 / 3.0, 1.0 / 300.0) == 100
    for period, dt in ((0.001, 0.0003), (0.001, 0.002), (0.001, 0.0), (0.001, float("nan"))):
        with pytest.raises(InvalidInput, match="whole number of physics steps"):
            physics_substeps(period, dt)
