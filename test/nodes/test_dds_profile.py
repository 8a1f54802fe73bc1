"""The package's Fast DDS profile (nodes/dds_profile.py, config/fastdds_profiles.xml): a 0.1 s
heartbeat, so that a reader's missed samples are repaired within sim_arm's exit linger; set
before the middleware starts, and never over a user's own choice."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from lwa4_posture_control.nodes import dds_profile

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def _heartbeat_s(path: Path) -> float:
    root = ET.parse(path).getroot()
    writers = [w for w in root.findall("p:publisher", NS) if w.get("is_default_profile") == "true"]
    assert len(writers) == 1, "one default writer profile"
    period = writers[0].find("p:times/p:heartbeatPeriod", NS)
    return int(period.find("p:sec", NS).text) + int(period.find("p:nanosec", NS).text) * 1e-9


def test_the_heartbeat_repairs_several_times_within_sim_arms_exit_linger():
    from lwa4_posture_control.nodes.sim_arm import EXIT_FLUSH_TIMEOUT_S
    heartbeat = _heartbeat_s(dds_profile.profile_path())
    assert 0 < heartbeat <= EXIT_FLUSH_TIMEOUT_S / 4
    assert heartbeat < 3.0 / 10                 # far below Fast DDS's default of 3 s


def test_the_profile_is_set_only_where_the_user_chose_nothing(tmp_path):
    package = dds_profile.profile_path()
    assert dds_profile.profile_for({}, tmp_path) == package
    assert dds_profile.profile_for({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, tmp_path) == package
    assert dds_profile.profile_for({"RMW_IMPLEMENTATION": "rmw_fastrtps_dynamic_cpp"},
                                   tmp_path) == package
    assert dds_profile.profile_for({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, tmp_path) is None
    for name in dds_profile.USER_CHOICES:
        assert dds_profile.profile_for({name: "/their/profile.xml"}, tmp_path) is None, name
    (tmp_path / "DEFAULT_FASTRTPS_PROFILES.xml").write_text("<profiles/>")
    assert dds_profile.profile_for({}, tmp_path) is None     # the file Fast DDS would load


def test_use_package_profile_writes_the_variable_fast_dds_reads(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    environ = {}
    assert dds_profile.use_package_profile(environ) == dds_profile.profile_path()
    assert environ == {dds_profile.PROFILE_VARIABLE: str(dds_profile.profile_path())}
    theirs = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/their/profile.xml"}
    assert dds_profile.use_package_profile(theirs) is None
    assert theirs == {"FASTRTPS_DEFAULT_PROFILES_FILE": "/their/profile.xml"}


BEFORE_INIT = r"""
import os, rclpy
from lwa4_posture_control.nodes.spin import run_node
seen = []
def init(*args, **kwargs):
    seen.append(os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"))
    raise RuntimeError("stop here")
rclpy.init = init
print(run_node(lambda: None, "probe", args=[]))
print(seen[0])
"""


def test_run_node_sets_the_profile_before_rclpy_init_starts_the_middleware(tmp_path):
    pytest.importorskip("rclpy")
    env = {k: v for k, v in os.environ.items()
           if k not in dds_profile.USER_CHOICES and k != "RMW_IMPLEMENTATION"}
    run = subprocess.run([sys.executable, "-c", BEFORE_INIT], capture_output=True, text=True,
                         timeout=120, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    code, seen = run.stdout.split()
    assert code == "2"                          # the failed init: one error line, exit 2
    assert Path(seen) == dds_profile.profile_path()
