"""The first compile of the kernels is announced once; a start with the cache is silent."""

import subprocess
import sys

from lwa4_posture_control.core.offline import warmup


def test_announced_only_while_the_cache_is_missing(tmp_path, monkeypatch):
    marker = tmp_path / "warmed-test"
    monkeypatch.setattr(warmup, "_marker", lambda: marker)
    heard = []
    assert warmup.needs_compile()
    warmup.warm_up(announce=heard.append)
    assert heard == [warmup.COMPILE_NOTICE] and marker.exists()
    assert not warmup.needs_compile()
    warmup.warm_up(announce=heard.append)
    assert warmup.warm_up_if_needed(heard.append) is False
    assert heard == [warmup.COMPILE_NOTICE]                 # silent with the cache


def test_without_a_known_cache_location_nothing_is_claimed(monkeypatch):
    monkeypatch.setattr(warmup, "_marker", lambda: None)   # numba missing or default location
    heard = []
    assert not warmup.needs_compile()
    assert warmup.warm_up_if_needed(heard.append) is False and heard == []


def test_entry_points_are_silent_with_the_cache(tmp_path):
    """Once warmed up, neither entry point may claim to compile. (The first run may compile:
    conftest warmed up these sources, but a core file edited since starts a new cache.)"""
    def module_run():
        run = subprocess.run([sys.executable, "-m", "lwa4_posture_control.core.offline.warmup"],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        return run
    module_run()
    module = module_run()
    assert "compiling" not in module.stdout + module.stderr
    assert module.stdout.startswith("lwa4_posture_control kernels ready"), module.stdout
    cli = subprocess.run([sys.executable, "-m", "lwa4_posture_control.app.cli", "experiment",
                          "--out", str(tmp_path / "exp"), "--duration", "0.01",
                          "--objective", "none"], capture_output=True, text=True, timeout=300)
    assert cli.returncode == 0, cli.stderr
    assert "compiling" not in cli.stdout + cli.stderr and "\r" not in cli.stdout
