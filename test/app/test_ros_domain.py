"""ros_domain: a process keeps one reserved ROS_DOMAIN_ID, and another process asking for the
same one gets a different domain while the first holds it."""

import subprocess
import sys

from lwa4_posture_control.app.ros_domain import FIRST, LAST, reserve_domain_id


def test_reserved_domain_is_stable_and_not_given_to_another_process():
    mine = reserve_domain_id()
    assert FIRST <= mine <= LAST and reserve_domain_id() == mine
    code = ("from lwa4_posture_control.app.ros_domain import reserve_domain_id; "
            f"print(reserve_domain_id(start={mine}))")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=60)
    assert other.returncode == 0, other.stderr
    theirs = int(other.stdout)
    assert FIRST <= theirs <= LAST and theirs != mine
