"""The core (and the analysis) stay ROS-free: importing them never loads rclpy."""

import subprocess
import sys


def test_core_and_analysis_do_not_import_rclpy():
    code = ("import importlib, pkgutil, sys\n"
            "import lwa4_posture_control.core as core, lwa4_posture_control.analysis as analysis\n"
            "for pkg in (core, analysis):\n"
            "    for info in pkgutil.iter_modules(pkg.__path__):\n"
            "        importlib.import_module(f'{pkg.__name__}.{info.name}')\n"
            "print('rclpy' in sys.modules)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
