"""run_node's loop hygiene: the start-up objects are frozen for the garbage collector,
so that a full collection during the run scans only what the run made."""

import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

FREEZE = r"""
import gc
from lwa4_posture_control.nodes.spin import freeze_startup_objects, run_node
from lwa4_posture_control.nodes.posture_controller import PostureControllerNode  # loads it all
tracked = len(gc.get_objects())
frozen = freeze_startup_objects()
left = len(gc.get_objects())
print(tracked, frozen, left)
"""


def test_freeze_moves_the_startup_objects_out_of_the_collectors_reach():
    run = subprocess.run([sys.executable, "-c", FREEZE], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    tracked, frozen, left = map(int, run.stdout.split())
    assert tracked > 10_000                     # what a full collection scanned before
    assert frozen >= tracked * 0.9              # (minus what the collect freed)
    assert left < tracked / 100, (tracked, frozen, left)
