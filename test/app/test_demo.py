"""``lwa4 demo`` end to end (real processes, private domain) and the launch file's syntax."""

import json
import os
import py_compile
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import domain_id, executable, processes_with_env, ros_env, wait_until  # noqa: E402

from lwa4_posture_control.nodes import scheduling  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
MARKER = "LWA4_TEST_DEMO_MARKER"


def _demo(args, tmp_path, timeout=240):
    marker = uuid.uuid4().hex
    env = ros_env(domain_id(), {MARKER: marker})
    result = subprocess.run([executable("lwa4"), "demo", *args], env=env, capture_output=True,
                            text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=tmp_path)
    # every descendant carries the marker, whatever its process group
    wait_until(lambda: not processes_with_env(MARKER, marker), 5,
               f"no processes left from lwa4 demo (left: {processes_with_env(MARKER, marker)})")
    return result


def test_demo_short_run_exits_0_with_summary_and_bags(tmp_path):
    out = tmp_path / "demo"
    result = _demo(["--duration", "1", "--out", str(out)], tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "lwa4 demo summary" in result.stdout and f"output: {out}" in result.stdout
    # one line per run; no progress line when stdout is not a terminal (here: a pipe)
    assert "run 1/2 minimize_force …" in result.stdout and "run 2/2 maximize_force …" in result.stdout
    assert "\r" not in result.stdout and "simulated (" not in result.stdout, result.stdout
    for objective in ("minimize_force", "maximize_force"):
        assert f"{objective}: done" in result.stdout, result.stdout
        assert "rejected 0" in result.stdout and "timeouts 0" in result.stdout, result.stdout
        logs = out / objective / "logs"
        assert (logs / "sim_arm.log").is_file() and (logs / "posture_controller.log").is_file()
        # sim_arm's progress lines (what the demo's progress line is drawn from)
        progress = [float(line.split(":", 1)[1]) for line in
                    (logs / "sim_arm.log").read_text().splitlines() if line.startswith("progress: ")]
        assert progress and progress == sorted(progress) and 0.0 < progress[-1] <= 1.0, progress
        # lockstep (the default mode): each loop on a CPU of its own, when there are two
        sim_cpus, controller_cpus = scheduling.loop_cpus()
        for name, cpus in (("sim_arm", sim_cpus), ("posture_controller", controller_cpus)):
            log = (logs / f"{name}.log").read_text()
            expected = (f"every thread of this process on CPU {cpus[0]}" if cpus
                        else "CPU affinity: every CPU")
            assert expected in log, f"{name}: no {expected!r} line"
        if (logs / "recorder.log").exists():
            assert (out / objective / "bag" / "metadata.yaml").is_file(), result.stdout
            # the contact monitor ran on the walking person's body points, recomputed offline
            assert f"contact {objective}: min distance" in result.stdout, result.stdout
            contact = json.loads((out / "metrics.json").read_text())[objective]["contact"]
            assert contact["samples_with_person"] > 0
            assert set(contact["agreement_with_contact_topic"]) >= {"distance", "reflected_mass"}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_demo_has_the_person_in_the_controller_from_the_first_cycle(tmp_path, mode):
    """What the start gate guarantees (docs/faults.md "Lockstep and the recorder"): human_publisher's t = 0 sample reaches
    the controller and the recorder before sim_arm's state 0, so the first cycle's u comes
    from the person and the contact monitor runs, and the bag starts with the person. What
    follows depends on human_publisher, which is not part of the lockstep, and is not
    asserted here (test/nodes/test_faults.py's demo test checks the whole run)."""
    from lwa4_posture_control.analysis.bag import load_run
    from lwa4_posture_control.core.safety.person_path import EllipseWalk, WalkingPerson
    from lwa4_posture_control.core.robot.model import ArmModel
    from lwa4_posture_control.nodes.human_publisher import default_parameters
    out = tmp_path / "demo"
    result = _demo(["--duration", "0.3", "--mode", mode, "--objective", "minimize_force",
                    "--no-analysis", "--out", str(out)], tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "warning" not in result.stderr, result.stderr      # every start wait succeeded
    logs = out / "minimize_force" / "logs"
    controller = (logs / "posture_controller.log").read_text()
    for topic in ("/human/position", "/human/body_points"):
        # the line the demo waited for, before the controller even subscribed /joint_states
        assert controller.index(f"first message on {topic}") < \
            controller.index("subscribed to /joint_states"), controller
    bag = out / "minimize_force" / "bag"
    if not (logs / "recorder.log").exists():
        pytest.skip("recorder not installed: no bag to check")
    run = load_run(bag, ArmModel().joint_names)
    names, diag = run.diagnostic_names, run.diagnostics
    first = int(diag.stamp_ns[0])   # realtime: the controller answers the newest state only
    assert first == 0 or mode == "realtime", diag.stamp_ns[:3]
    assert diag.values[0, names.index("direction_from_human")] == 1.0
    assert int(run.contact.stamp_ns[0]) == first, run.contact.stamp_ns[:3]   # the monitor ran
    # the bag's first person messages: the path at t = 0 with the package's parameters
    p = default_parameters()
    path = EllipseWalk(p["center"], p["radii"], p["height"], p["period"], p["phase"],
                       p["approach_point"], p["approach_distance"], p["approach_phase"])
    assert int(run.human.stamp_ns[0]) == 0 and int(run.body_points.stamp_ns[0]) == 0
    assert run.human.values[0] == pytest.approx(path.at(0.0), abs=1e-12)
    assert run.body_points.points[0] == pytest.approx(
        WalkingPerson(path, p["reach_distance"]).at(0.0), abs=1e-12)
    # repeated until human_publisher had /clock: every stamp-0 sample is the path's start
    held = run.human.stamp_ns == 0
    assert np.count_nonzero(held) >= 1
    assert np.allclose(run.human.values[held], path.at(0.0), atol=1e-12)


def test_demo_node_failing_to_start_is_named_and_leaves_nothing(tmp_path):
    result = _demo(["--duration", "1", "--objective", "no_such_objective",
                    "--out", str(tmp_path / "bad")], tmp_path, timeout=120)
    assert result.returncode != 0
    assert "posture_controller" in result.stderr and "no_such_objective" in result.stderr, \
        result.stderr


def test_launch_file_compiles(tmp_path):
    py_compile.compile(str(REPO / "launch" / "demo.launch.py"), cfile=str(tmp_path / "x.pyc"),
                       doraise=True)
