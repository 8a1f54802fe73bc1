"""A private ROS_DOMAIN_ID per process, reserved against the other processes that use this
module on the same machine (test runs, ``lwa4 demo``), so two of them never share a domain.

Deriving the domain from the pid alone (1 + pid mod 101) let two suites run at the same time
on one machine pick the same domain now and then: a controller then received the other run's
joint states. ``reserve_domain_id`` starts at that pid-derived domain and takes the first one
whose lock file (``<tmp>/lwa4-ros-domain-<id>.lock``, an advisory ``flock``) no other process
holds; the lock lasts as long as this process. Other ROS software does not take these locks.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

FIRST, LAST = 1, 101        # domains used (0 is ROS's default; keep clear of it)
_held: dict[int, object] = {}   # domain -> open lock file, kept for the process's lifetime


def reserve_domain_id(start: int | None = None) -> int:
    """A domain in FIRST..LAST held by this process (the same one on every call).

    Args:
        start: the domain to try first (default 1 + pid mod 101); the next ones follow.
    """
    if _held:
        return next(iter(_held))
    count = LAST - FIRST + 1
    first = (FIRST + os.getpid() % count) if start is None else start
    for offset in range(count):
        domain = FIRST + (first - FIRST + offset) % count
        if _try_lock(domain):
            return domain
    return first    # every lock taken (or no temp dir): fall back to the pid-derived domain


def _try_lock(domain: int) -> bool:
    path = Path(tempfile.gettempdir()) / f"lwa4-ros-domain-{domain}.lock"
    try:
        handle = open(path, "a")
    except OSError:
        return False
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return False
    _held[domain] = handle
    return True
