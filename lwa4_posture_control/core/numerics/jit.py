"""The compiler of the per-cycle kernels: numba's ``njit(cache=True)``, or plain Python.

The kernels (pseudo_inverse.py, limits.py, objectives.py, controller.py, model.py,
simulator.py, …) are written once, as loops over preallocated float64 arrays, and are the
only implementation of their mathematics. numba is optional: without it (or with numba's
own ``NUMBA_DISABLE_JIT=1``) ``jit`` returns the function unchanged and the same code runs
as ordinary Python — the same numbers, but a control cycle then takes ~0.6 ms instead of
~15 µs (the offline experiment runs at ~1.5× real time instead of ~25×). ``COMPILED`` says
which; test/core/numerics/test_jit.py checks that both give the same results.

Cache: numba checks a cached kernel against its own source file only, not against the files
of the kernels it calls (numba issue #1833), and our kernels call across core modules. So the
cache lives in ``core/__pycache__/numba-<hash of every core module>`` (every subpackage,
walked recursively): editing any core file starts a fresh cache instead of running stale code. (Non-writable installs, whose files do
not change, keep numba's default cache location.) A first compile takes some seconds:
``python -m lwa4_posture_control.core.offline.warmup`` does it once.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

try:
    import numba
    from numba.core import config as _numba_config
except ImportError:   # numba is optional: the kernels run as plain Python
    numba = None

_CORE = Path(__file__).resolve().parents[1]   # core/, whose subpackages hold the kernels

COMPILED = numba is not None and not _numba_config.DISABLE_JIT


def _cache_dir() -> str | None:
    """core/__pycache__/numba-<hash>, created if the tree is writable (else None)."""
    digest = hashlib.sha256()
    for path in sorted(_CORE.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        digest.update(path.relative_to(_CORE).as_posix().encode() + b"\0" + path.read_bytes())
    pycache = _CORE / "__pycache__"
    target = pycache / f"numba-{digest.hexdigest()[:16]}"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(target, os.W_OK):
        return None
    for old in pycache.glob("numba-*"):   # caches of earlier versions of the sources
        if old != target:
            shutil.rmtree(old, ignore_errors=True)
    return str(target)


_CACHE_DIR = _cache_dir() if COMPILED else None


def cache_directory() -> str | None:
    """Where the kernels are cached (None: numba's default location, or not compiled)."""
    return _CACHE_DIR


def jit(function):
    """``function`` compiled in nopython mode with an on-disk cache (or unchanged, see above)."""
    if not COMPILED:
        return function
    if _numba_config.CACHE_DIR or _CACHE_DIR is None:   # a user's NUMBA_CACHE_DIR wins
        return numba.njit(cache=True)(function)
    # numba picks a function's cache directory when it is decorated, from config.CACHE_DIR
    saved = _numba_config.CACHE_DIR
    _numba_config.CACHE_DIR = _CACHE_DIR
    try:
        return numba.njit(cache=True)(function)
    finally:
        _numba_config.CACHE_DIR = saved
