"""The core, the interface, the analysis, the sweep and the parameter schemas stay ROS-free: importing every module of
them, subpackages included, never loads rclpy, and none of them imports the node package
(arrows point down: nodes use them)."""

import subprocess
import sys

_IMPORT_ALL = ("import importlib, pkgutil, sys\n"
               "import lwa4_posture_control.interface\n"
               "import lwa4_posture_control.core as core, lwa4_posture_control.analysis as analysis\n"
               "import lwa4_posture_control.sweep as sweep\n"
               "import lwa4_posture_control.parameters as parameters\n"
               "names = []\n"
               "for pkg in (core, analysis, sweep, parameters):\n"
               "    for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
               "        importlib.import_module(info.name)\n"
               "        names.append(info.name)\n"
               "print('rclpy' in sys.modules,\n"
               "      sorted(m for m in sys.modules if m.startswith('lwa4_posture_control.nodes')))\n"
               "print(' '.join(names))\n")


def test_core_interface_and_analysis_import_neither_rclpy_nor_the_nodes():
    result = subprocess.run([sys.executable, "-c", _IMPORT_ALL], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    verdict, imported = result.stdout.strip().splitlines()
    assert verdict == "False []", result.stdout
    # the walk reached the subpackages' modules, not only the top level of each package
    assert "lwa4_posture_control.core.robot.model" in imported.split(), imported
    assert "lwa4_posture_control.core.safety.governor" in imported.split(), imported
    assert "lwa4_posture_control.parameters.schema" in imported.split(), imported
