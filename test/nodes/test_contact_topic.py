"""posture_controller's person input and contact output over real DDS (isolated domain,
bounded waits): /human/body_points and /human/position in, /posture_controller/contact and
the contact markers out, every bad person input refused with a warning, bad start-up
parameters refused with one line and exit code 2.

The controller is driven by joint states published from the test (test_posture_controller's
FakeSim): we choose q, q̇ and the simulated time, so each published contact can be compared
with an offline evaluation of the same state by the core's contact monitor.
"""

import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_helpers import (RosProbe, check_startup_errors, domain_id, start_node,  # noqa: E402
                         stop_process, wait_until)
from test_posture_controller import Q0, FakeSim  # noqa: E402

from lwa4_posture_control.core.safety.body_model import load_body_model  # noqa: E402
from lwa4_posture_control.core.control.config import ControllerConfig  # noqa: E402
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor  # noqa: E402
from lwa4_posture_control.core.safety.person_path import FixedPosition, WalkingPerson  # noqa: E402
from lwa4_posture_control.core.robot.visual import speed_ratio_color  # noqa: E402
from lwa4_posture_control.interface import CONTACT_NAMES  # noqa: E402
from lwa4_posture_control.interface import CONTACT_TOPIC, HUMAN_BODY_POINTS_TOPIC  # noqa: E402
from lwa4_posture_control.nodes.qos import stream_qos  # noqa: E402
from lwa4_posture_control.nodes.stamps import stamp_to_nanoseconds  # noqa: E402

PARAMS = {"human_timeout": 0.5, "direction_time_constant": 0.05}
WAIT = 10.0
QD = np.array([0.05, -0.1, 0.2, 0.1, -0.05, 0.1, 0.0])    # rad/s: a moving arm, v_c ≠ 0
PERSON = WalkingPerson(FixedPosition((-0.45, 0.35, 0.65))).at(0.0)   # head, chest, hands
CONFIG = ControllerConfig.from_parameters(PARAMS)


@pytest.fixture(scope="module")
def model():
    from lwa4_posture_control.core.robot.model import ArmModel
    return ArmModel()


@pytest.fixture(scope="module")
def monitor(model):
    return ContactMonitor(model, load_body_model())


STARTUP = 120.0    # s: a node's start-up (kernels loaded or compiled) on a loaded machine


class ContactSim(FakeSim):
    """FakeSim plus the person's body points and the contact topic."""

    def __init__(self, probe, proc):
        from geometry_msgs.msg import PoseArray
        from sensor_msgs.msg import JointState
        wait_until(lambda: "contact monitor:" in proc.stderr or proc.poll() is not None, STARTUP,
                   f"the controller's start-up\n{proc.output()}")
        super().__init__(probe, proc)
        self.body = probe.publisher(HUMAN_BODY_POINTS_TOPIC, PoseArray)
        self.contacts = probe.subscribe(CONTACT_TOPIC, JointState, stream_qos())
        probe.wait_for_subscribers(self.body, 1, WAIT)
        wait_until(lambda: probe.node.count_publishers(CONTACT_TOPIC) >= 1, WAIT,
                   "the contact publisher")

    def publish_body(self, points, frame="arm_base_link"):
        from geometry_msgs.msg import Pose, PoseArray
        msg = PoseArray()
        msg.header.frame_id = frame
        for p in np.asarray(points, dtype=float).reshape(-1, 3):
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
            msg.poses.append(pose)
        self.body.publish(msg)

    def contact_for(self, ns):
        return next((c for c in reversed(self.contacts.messages)
                     if stamp_to_nanoseconds(c.header.stamp) == ns), None)

    def step_with_contact(self, publish=None, **kw):
        """Send states with the same q, q̇ (publishing the person first each time) until one
        of them is answered with a contact; returns (stamp ns, contact values by name)."""
        sent = []

        def attempt():
            if publish is not None:
                publish()
            sent.append(self.send(**kw))
            self.answer(sent[-1])
            self._wait_contact(sent[-1], 0.1)    # published right after the diagnostics
            for ns in reversed(sent):             # a late contact of an earlier state counts too
                contact = self.contact_for(ns)
                if contact is not None:
                    return ns, dict(zip(contact.name, contact.position))
            return None
        return wait_until(attempt, 3 * WAIT, f"a contact message\n{self.proc.output()}",
                          interval=0.0)

    def _wait_contact(self, ns, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            contact = self.contact_for(ns)
            if contact is not None:
                return contact
            time.sleep(0.01)
        return None

    def no_contact(self, ns, settle=0.3):
        """True if no contact answers state ns within ``settle`` s of its command."""
        return self._wait_contact(ns, settle) is None


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    domain = domain_id()
    proc = start_node("posture_controller", PARAMS, domain=domain,
                      log_dir=tmp_path_factory.mktemp("contact"))
    try:
        with RosProbe(domain, name="contact_topic_test") as probe:
            fake = ContactSim(probe, proc)
            fake.first = fake.answer(fake.send(t=0.0))
            yield fake
    finally:
        stop_process(proc)


def _offline(monitor, model, q, qd, body_points):
    return monitor.evaluate(model.state(q, qd), body_points).values


def test_no_person_no_contact_topic(sim):
    ns = sim.send()
    sim.answer(ns)
    assert sim.no_contact(ns)


def test_contact_from_body_points_equals_an_offline_evaluation_of_the_same_state(sim, model,
                                                                                 monitor):
    ns, values = sim.step_with_contact(lambda: sim.publish_body(PERSON), q=Q0, qd=QD)
    assert list(values) == list(CONTACT_NAMES)
    expected = _offline(monitor, model, Q0, QD, BodyPoints(PERSON, CONFIG.body_point_radii,
                                                           CONFIG.body_point_regions))
    got = np.array([values[n] for n in CONTACT_NAMES])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert values["approach_speed"] != 0.0 and values["distance"] > 0.0
    names = load_body_model().names
    assert names[int(values["body_region"])] in CONFIG.body_point_regions


def test_contact_from_the_human_position_uses_its_region_and_radius(tmp_path, model, monitor):
    """A controller that only gets /human/position: one sphere of human_radius in
    human_body_region (set here to face, 0.1 m)."""
    domain = 1 + (domain_id() + 37) % 101       # not the module fixture's controller
    params = {**PARAMS, "human_body_region": "face", "human_radius": 0.1}
    proc = start_node("posture_controller", params, domain=domain, log_dir=tmp_path)
    point = [-0.3, 0.4, 0.9]
    try:
        with RosProbe(domain, name="contact_point_test") as probe:
            fake = ContactSim(probe, proc)
            fake.answer(fake.send(t=0.0))
            _, values = fake.step_with_contact(lambda: fake.publish_human(point), q=Q0, qd=QD)
    finally:
        stop_process(proc)
    expected = _offline(monitor, model, Q0, QD, BodyPoints.single(point, 0.1, "face"))
    np.testing.assert_allclose([values[n] for n in CONTACT_NAMES], expected, rtol=1e-12,
                               atol=1e-15)
    assert load_body_model().names[int(values["body_region"])] == "face"


@pytest.mark.parametrize("case", ["wrong_length", "wrong_frame", "not_finite", "absurd"])
def test_bad_body_points_are_refused_and_the_previous_ones_kept(sim, model, monitor, case):
    good = PERSON
    sim.step_with_contact(lambda: sim.publish_body(good), q=Q0, qd=QD)
    bad, frame, log = {
        "wrong_length": (good[:3], "arm_base_link", "3 body points but body_point_regions has 4"),
        "wrong_frame": (good, "world", "/human/body_points in frame 'world' ignored"),
        "not_finite": (np.where(np.eye(4, 3) > 0, np.nan, good), "arm_base_link",
                       "body points rejected: body points must be finite"),
        "absurd": (good + np.array([0.0, 0.0, 5e3]), "arm_base_link",
                   "body points rejected: body points must be finite"),
    }[case]

    def refused():    # the core checks the points at the next cycle: keep cycling until it did
        sim.publish_body(bad, frame=frame)
        sim.step(t=sim.t)      # same simulated time: the good points must not go stale meanwhile
        return log in sim.proc.stderr + sim.proc.stdout
    wait_until(refused, WAIT, f"log line {log!r}\n{sim.proc.output()}", interval=0.0)
    q = Q0 + 0.01
    ns, values = sim.step_with_contact(q=q, qd=QD)     # no new person: the good ones are kept
    expected = _offline(monitor, model, q, QD, BodyPoints(good, CONFIG.body_point_radii,
                                                          CONFIG.body_point_regions))
    np.testing.assert_allclose([values[n] for n in CONTACT_NAMES], expected, rtol=1e-12,
                               atol=1e-15)


def test_stale_person_stops_the_contact_topic_until_it_is_back(sim):
    sim.step_with_contact(lambda: sim.publish_body(PERSON), q=Q0, qd=QD)
    sim.t += PARAMS["human_timeout"] + 0.1          # no person for longer than the timeout
    ns = sim.send(q=Q0, qd=QD)
    sim.answer(ns)
    assert sim.no_contact(ns)
    sim.log_contains("no valid person input for 0.5 s (human_timeout)")
    sim.step_with_contact(lambda: sim.publish_body(PERSON), q=Q0, qd=QD)
    sim.log_contains("person known: contact monitor on")


def test_contact_markers_join_the_closest_pair_coloured_by_the_speed_ratio(sim):
    ns, values = sim.step_with_contact(lambda: sim.publish_body(PERSON), q=Q0, qd=QD)

    def contact_markers():
        for array in reversed(sim.markers.messages):
            line = next((m for m in array.markers if m.ns == "contact" and m.id == 0
                         and m.action == m.ADD and m.header.stamp.sec * 10**9 +
                         m.header.stamp.nanosec == ns), None)
            if line is not None:
                return array
        return None
    array = wait_until(contact_markers, WAIT, "contact markers for the last state")
    line = next(m for m in array.markers if m.ns == "contact" and m.id == 0)
    text = next(m for m in array.markers if m.ns == "contact" and m.id == 1)
    start, end = ([p.x, p.y, p.z] for p in line.points)
    assert start == pytest.approx([values[f"contact_point_{a}"] for a in "xyz"])
    assert end == pytest.approx([values[f"body_point_{a}"] for a in "xyz"])
    assert (line.color.r, line.color.g, line.color.b) == pytest.approx(
        speed_ratio_color(values["speed_ratio"]))
    region = load_body_model().names[int(values["body_region"])]
    assert text.text.startswith(f"{region}: v_max {values['permissible_speed']:.2f} m/s")
    assert any(m.ns == "body_points" and len(m.points) == 4 for m in array.markers)


def test_bad_contact_startup_parameters_exit_2_with_one_line(tmp_path):
    bad_model = tmp_path / "body.yaml"
    bad_model.write_text("regions:\n  - {name: chest, max_force: 140, transient_factor: 2, "
                         "stiffness: 25}\n")                 # mass missing
    cases = [({"body_point_regions": ["chest", "elbow"], "body_point_radii": [0.1, 0.1]},
              "parameter body_point_regions: unknown body region 'elbow'"),
             ({"human_body_region": "knee"}, "parameter human_body_region: unknown body region"),
             ({"body_point_radii": [0.1, 0.2]}, "parameter body_point_radii:"),
             ({"body_model_file": str(tmp_path / "missing.yaml")}, "parameter body_model_file:"),
             ({"body_model_file": str(bad_model)}, "parameter body_model_file:"),
             ({"human_radius": -0.1}, "parameter human_radius:")]
    procs = check_startup_errors("posture_controller", cases, tmp_path)
    assert "missing field 'mass'" in procs[4].stderr
