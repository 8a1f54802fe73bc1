"""The Fast DDS profile a node process starts with (config/fastdds_profiles.xml).

Fast DDS resends a sample a reliable reader missed only when the reader answers the writer's
periodic HEARTBEAT, every 3 s by default. A reader starved on a loaded machine (the recorder,
below the loops' priority) drops samples on the way; sim_arm lingers 0.5 s at exit
(``EXIT_FLUSH_TIMEOUT_S``), so the last ~0.15 s of /joint_states and /clock it had sent were
never repaired and the bag missed them. The package's profile sets the heartbeat period to
0.1 s (nothing else: every ROS QoS is still the node's).

It applies only where it cannot override a user's choice: the RMW is Fast DDS
(``RMW_IMPLEMENTATION`` unset or ``rmw_fastrtps_*``), no profile file is set
(``FASTRTPS_DEFAULT_PROFILES_FILE``, ``FASTDDS_DEFAULT_PROFILES_FILE``), ``SKIP_DEFAULT_XML``
is unset and the working directory holds no ``DEFAULT_FASTRTPS_PROFILES.xml`` (the file Fast
DDS would load). Set before ``rclpy.init``, which starts the middleware.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILE_FILE = "fastdds_profiles.xml"
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"   # the name Fast DDS 2.x (Jazzy) reads
USER_CHOICES = (PROFILE_VARIABLE, "FASTDDS_DEFAULT_PROFILES_FILE", "SKIP_DEFAULT_XML")
LOCAL_PROFILES = ("DEFAULT_FASTRTPS_PROFILES.xml", "DEFAULT_FASTDDS_PROFILES.xml")


def profile_path() -> Path:
    from ..resources import config_path
    return config_path(PROFILE_FILE)


def profile_for(environ, cwd: Path) -> Path | None:
    """The profile to set in ``environ`` (None: the user chose, or the RMW is not Fast DDS)."""
    rmw = environ.get("RMW_IMPLEMENTATION", "")
    if rmw and not rmw.startswith("rmw_fastrtps"):
        return None
    if any(name in environ for name in USER_CHOICES):
        return None
    if any((cwd / name).exists() for name in LOCAL_PROFILES):
        return None
    try:
        return profile_path()
    except FileNotFoundError:   # an install without config/: Fast DDS's defaults
        return None


def use_package_profile(environ=os.environ) -> Path | None:
    """Set the package's profile for this process (``profile_for``); returns it if set."""
    path = profile_for(environ, Path.cwd())
    if path is not None:
        environ[PROFILE_VARIABLE] = str(path)
    return path
