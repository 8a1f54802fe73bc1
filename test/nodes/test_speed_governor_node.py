"""posture_controller's speed governor over real DDS (isolated domain, bounded waits): the
/posture_controller/speed_scaling topic and the diagnostics' speed_scaling/path_time, the
runtime parameters (invalid values refused, nothing changes), and a stale person slowing the
path to stale_scaling. The mathematics is tested offline (test/core/safety/test_governor*.py)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_helpers import RosProbe, domain_id, start_node, stop_process, wait_until  # noqa: E402
from test_posture_controller import PARAMS, Q0, WAIT, FakeSim, _get, _set  # noqa: E402

from lwa4_posture_control.core.safety.governor import stop_time  # noqa: E402
from lwa4_posture_control.interface import SPEED_SCALING_TOPIC  # noqa: E402
from lwa4_posture_control.nodes.qos import stream_qos  # noqa: E402


@pytest.fixture(scope="module")
def model():
    from lwa4_posture_control.core.robot.model import ArmModel
    return ArmModel()


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    from std_msgs.msg import Float64
    domain = 1 + (domain_id() + 40) % 101       # not test_posture_controller's controllers
    proc = start_node("posture_controller", PARAMS, domain=domain,
                      log_dir=tmp_path_factory.mktemp("governor"))
    try:
        with RosProbe(domain, name="speed_governor_test") as probe:
            fake = FakeSim(probe, proc)
            fake.scaling = probe.subscribe(SPEED_SCALING_TOPIC, Float64, stream_qos())
            wait_until(lambda: probe.node.count_publishers(SPEED_SCALING_TOPIC) >= 1, WAIT,
                       "the speed_scaling publisher")
            fake.answer(fake.send(t=0.0))
            yield fake
    finally:
        stop_process(proc)


def test_speed_scaling_topic_and_diagnostics_while_the_governor_is_off(sim):
    _, _, diag = sim.step()
    assert diag["speed_scaling"] == 1.0
    assert diag["path_time"] == pytest.approx(sim.t, abs=1e-9)    # the state's time since t = 0
    wait_until(lambda: len(sim.scaling.messages) >= 2, WAIT, "speed_scaling messages")
    assert all(m.data == 1.0 for m in sim.scaling.messages)


def test_invalid_governor_values_are_refused_and_nothing_changes(sim):
    refused = [({"speed_governor": "fast"}, "speed_governor must be one of off, iso_ts_15066"),
               ({"safety_factor": 0.0}, "safety_factor"),
               ({"safety_factor": 1.5}, "safety_factor"),
               ({"safety_factor": 1}, "type"),                  # an integer for a double
               ({"pfl_distance": -1.0}, "pfl_distance"),
               ({"pfl_distance": float("nan")}, "pfl_distance"),
               ({"stale_scaling": 2.0}, "stale_scaling")]
    for values, reason in refused:
        (result,) = _set(sim.probe, **values)
        assert not result.successful, values
        assert reason in result.reason, (values, result.reason)
    assert _get(sim.probe, "speed_governor", "safety_factor", "pfl_distance", "stale_scaling") == [
        "off", 0.8, 0.3, 0.25]


def test_a_stale_person_slows_the_path_to_stale_scaling(sim, model):
    assert _set(sim.probe, speed_governor="iso_ts_15066", stale_scaling=0.5)[0].successful
    try:
        far = model.tip_position(Q0) + [3.0, 0.0, 0.0]          # seen, beyond pfl_distance
        sim.publish_human(far)
        wait_until(lambda: sim.step() and "person known" in sim.proc.stderr + sim.proc.stdout,
                   WAIT, f"the controller seeing the person\n{sim.proc.output()}")
        _, _, diag = sim.step()
        assert diag["speed_scaling"] == 1.0
        # silent for human_timeout: stale; then σ falls to stale_scaling within stop_time
        steps = int((PARAMS["human_timeout"] + stop_time(0.5)) / 0.01) + 3
        scalings = [sim.step()[2]["speed_scaling"] for _ in range(steps)]
        assert scalings[-1] == pytest.approx(0.5, abs=1e-12)
        assert all(b <= a for a, b in zip(scalings, scalings[1:]))   # never faster meanwhile
        wait_until(lambda: sim.scaling.messages[-1].data == pytest.approx(0.5), WAIT,
                   "speed_scaling 0.5 on the topic")
    finally:
        assert _set(sim.probe, speed_governor="off", stale_scaling=0.25)[0].successful
