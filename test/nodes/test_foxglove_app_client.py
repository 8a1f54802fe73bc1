"""The live view as the Foxglove app's own client code sees it (tools/foxglove_app_check.py).

The app cannot run here; its npm libraries can: @foxglove/ws-protocol connects to the real
``lwa4 demo --live`` on 127.0.0.1, @foxglove/rosmsg parses every advertised schema,
@foxglove/rosmsg2-serialization and protobufjs decode the messages (tools/foxglove_app_client).
One run of the wrapper, with the layout plus one panel of deliberately wrong paths, checks:
every path of the real layout resolves in every decoded message (a named vector's element is
the one its label names), ≥ 100 decoded joint states, every schema parses, the link frames
follow the URDF on /robot_description and /joint_states and change (the arm moves), every
real panel's verdict is PASS and the wrong panel's is FAIL for the wrong paths; nothing is
left running. Needs ``node`` and ``npm`` (and, for the first install, the npm registry):
skipped otherwise. The verdict logic is also checked on doctored summaries, without node.
"""

import copy
import importlib.util
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import domain_id, processes_with_env, start_command, stop_process  # noqa: E402

from lwa4_posture_control import interface, resources  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
WRAPPER = ROOT / "tools" / "foxglove_app_check.py"
SECONDS = 10.0          # the client's watch
RUN_TIMEOUT = 90.0      # the whole wrapper run (start, watch, stop), first install aside
INSTALL_TIMEOUT = 300.0
BOGUS = {"Plot!bogus": {"paths": [
    {"value": "/posture_controller/diagnostics.position[999]", "label": "nothing: beyond the names"},
    {"value": "/posture_controller/speed_scaling.datum", "label": "no such field"}]}}


def _load_wrapper():
    spec = importlib.util.spec_from_file_location("foxglove_app_check", WRAPPER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


check = _load_wrapper()


def _registry_answers(npm: str) -> bool:
    try:
        return subprocess.run([npm, "ping"], capture_output=True, timeout=30,
                              stdin=subprocess.DEVNULL).returncode == 0
    except subprocess.TimeoutExpired:
        return False


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The wrapper's JSON summary of one live run watched with the layout + BOGUS."""
    pytest.importorskip("rclpy")
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are not on PATH (Foxglove's client libraries run on Node.js)")
    if check.needs_install():
        if not _registry_answers(npm):
            pytest.skip("the npm registry does not answer: Foxglove's client libraries cannot "
                        "be installed (npm ci)")
        check.install_client(npm)     # outside the run's bound: a first install downloads
    work = tmp_path_factory.mktemp("foxglove_app")
    config = json.loads(resources.config_path("foxglove_layout.json").read_text())
    config["configById"].update(BOGUS)
    doctored = work / "layout.json"
    doctored.write_text(json.dumps(config))
    marker = f"foxglove-app-{time.monotonic_ns()}"
    proc = start_command([sys.executable, str(WRAPPER), "--seconds", f"{SECONDS:g}",
                          "--layout", str(doctored), "--json", str(work / "summary.json")],
                         "foxglove_app_check", domain=domain_id(),
                         env={"LWA4_TEST_MARKER": marker}, log_dir=work)
    try:
        code = proc.wait(RUN_TIMEOUT)
    finally:
        stop_process(proc)
    left = processes_with_env("LWA4_TEST_MARKER", marker)
    assert left == [], f"processes left running: {left}\n{proc.output()}"
    assert (work / "summary.json").is_file(), proc.output()
    return {"code": code, "summary": json.loads((work / "summary.json").read_text()),
            "output": proc.output()}


def test_every_layout_path_resolves_in_every_decoded_message(run):
    panels = run["summary"]["panels"]
    real = [pid for pid in panels if pid not in BOGUS]
    checked = 0
    for pid in real:
        for entry in panels[pid]["paths"]:
            assert entry["schema_error"] is None and entry["syntax_error"] is None, entry
            assert entry["messages"] >= check.MIN_MESSAGES, entry
            assert entry["resolved"] == entry["messages"] and entry["unresolved"] == 0, entry
            if entry["label"] and entry["topic"] in (interface.DIAGNOSTICS_TOPIC,
                                                     interface.CONTACT_TOPIC):   # a plotted element
                index = int(entry["path"].rsplit("[", 1)[1].rstrip("]"))
                names = (interface.DIAGNOSTIC_NAMES if entry["topic"] == interface.DIAGNOSTICS_TOPIC
                         else interface.CONTACT_NAMES)
                # the decoded message's name[i] is the layout's label and the layout module's
                assert entry["names"] == [names[index]] == [entry["label"].split(":")[0]], entry
            checked += 1
    assert checked >= 9, f"only {checked} paths in the layout's panels"


def test_joint_states_and_every_schema_decode(run):
    channels = run["summary"]["channels"]
    assert channels[interface.JOINT_STATES_TOPIC]["messages"] >= 100, channels[interface.JOINT_STATES_TOPIC]
    assert set(channels) >= set(interface.SYSTEM_TOPICS) - {interface.ROSOUT_TOPIC}
    for topic, channel in channels.items():
        assert channel["schema_parsed"], (topic, channel["schema_error"])
        assert channel["decode_errors"] == [], (topic, channel["decode_errors"])
    assert channels["/tf"]["schema_fields_missing"] == []   # every published FrameTransform field


def test_link_frames_follow_the_urdf_and_the_joint_states_and_the_arm_moves(run):
    arm = run["summary"]["arm"]
    assert arm["urdf"]["parsed"], arm["urdf"]
    assert arm["links_without_transform"] == [] and arm["transform_children_not_in_urdf"] == []
    revolute = [j for j in arm["joints"] if j["type"] == "revolute"]
    assert len(revolute) == 7
    for joint in revolute:
        assert joint["angle_vs_joint_states"]["compared"] > 0, joint
        assert joint["angle_vs_joint_states"]["max_error_rad"] < 1e-9, joint
        assert joint["max_origin_error_m"] < 1e-9, joint
    moved = [j for j in revolute
             if j["angle_range_rad"]["max"] - j["angle_range_rad"]["min"] > check.MOVED_RAD]
    assert moved, "no link frame changed: the arm does not move in the 3D panel"
    assert any(t["max_rotation_change_rad"] > check.MOVED_RAD for t in arm["transforms"])


def test_verdicts_pass_for_the_layout_and_fail_for_wrong_paths(run):
    verdicts = run["summary"]["verdicts"]
    config = json.loads(resources.config_path("foxglove_layout.json").read_text())
    for pid in [*config["configById"], "channels"]:
        assert verdicts[pid][0], f"{pid}: {verdicts[pid][1]}\n{run['output']}"
    ok, text = verdicts["Plot!bogus"]
    assert not ok and "position[999]" in text and "datum" in text, text
    assert run["code"] == 1, run["output"]            # one FAIL makes the exit code 1
    assert run["summary"]["subprotocol_used"] == "foxglove.sdk.v1"


# --------------------------------------------------------------------------- without node

def _summary():
    """A minimal summary of the client's shape in which every verdict passes."""
    path = {"path": "/posture_controller/diagnostics.position[1]", "label": "force_measure: f",
            "timestamp_method": "receiveTime", "syntax_error": None,
            "topic": "/posture_controller/diagnostics", "advertised": True,
            "schema_type": "float64", "schema_error": None, "messages": 50, "resolved": 50,
            "unresolved": 0, "not_numeric": 0, "names": ["force_measure"],
            "range": {"min": 0.2, "max": 0.3, "count": 50, "non_finite": 0}}
    seen = {"advertised": True, "messages": 50, "schema_parsed": True}
    return {"panels": {"Plot!force": {"kind": "Plot", "paths": [path], "children": [],
                                      "topics": {"/posture_controller/diagnostics": seen}},
                       "Tab!t": {"kind": "Tab", "paths": [], "children": ["Plot!force"],
                                 "topics": {}}},
            "channels": {}, "arm": {}}


@pytest.mark.parametrize("damage, expected", [
    (lambda e: e.update(resolved=49, unresolved=1), "resolves in 49 of 50"),
    (lambda e: e.update(names=["force_transmission_ratio"]), "the label says"),
    (lambda e: e.update(schema_error="no field positions"), "not in the schema"),
    (lambda e: e.update(messages=2, resolved=2), "2 messages"),
    (lambda e: e["range"].update(non_finite=3), "non-finite"),
])
def test_a_damaged_path_fails_its_panel_and_the_tab_that_shows_it(damage, expected):
    good = check.panel_verdicts(_summary())
    assert good["Plot!force"][0] and good["Tab!t"][0], good
    summary = copy.deepcopy(_summary())
    damage(summary["panels"]["Plot!force"]["paths"][0])
    verdicts = check.panel_verdicts(summary)
    assert not verdicts["Plot!force"][0] and expected in verdicts["Plot!force"][1], verdicts
    assert not verdicts["Tab!t"][0]


@pytest.mark.parametrize("url, ok", [("ws://127.0.0.1:8765", True), ("ws://localhost:8765", True),
                                     ("ws://[::1]:8765", True), ("ws://10.0.0.1:8765", False),
                                     ("ws://example.org:8765", False),
                                     ("http://127.0.0.1:8765", False)])
def test_the_check_reaches_only_this_machine(url, ok):
    assert check._loopback_url(url) is ok
