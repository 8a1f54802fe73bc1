"""launch/demo.launch.py gives the nodes the same scheduling as ``lwa4 demo``: in realtime no
``realtime_priority`` of its own (the nodes' defaults from their config files: FIFO 50 for the
loops, 20 for the recorder), in lockstep ``realtime_priority: 0`` for the controller and the
recorder (sim_arm asks for nothing in lockstep by itself).

``launch``/``launch_ros`` are not on PyPI's path here, so the file runs against stand-ins that
record what it builds: every ``Node``'s parameters, and the ``OpaqueFunction`` evaluated with
a context holding the launch arguments."""

import sys
import types
from pathlib import Path

import pytest

from lwa4_posture_control.nodes.scheduling import LOCKSTEP_PARAMETERS

REPO = Path(__file__).resolve().parents[2]     # laid out like the package's share directory
LAUNCH_FILE = REPO / "launch" / "demo.launch.py"


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.arguments[self.name]


def _stand_ins() -> dict:
    modules = {name: types.ModuleType(name) for name in (
        "ament_index_python", "ament_index_python.packages", "launch", "launch.actions",
        "launch.conditions", "launch.event_handlers", "launch.events", "launch.substitutions",
        "launch_ros", "launch_ros.actions", "launch_ros.parameter_descriptions")}
    modules["ament_index_python.packages"].get_package_share_directory = lambda p: str(REPO)
    modules["launch"].LaunchDescription = _Recorded
    for name in ("DeclareLaunchArgument", "EmitEvent", "OpaqueFunction", "RegisterEventHandler"):
        setattr(modules["launch.actions"], name, type(name, (_Recorded,), {}))
    for name in ("IfCondition", "LaunchConfigurationEquals"):
        setattr(modules["launch.conditions"], name, _Recorded)
    modules["launch.event_handlers"].OnProcessExit = _Recorded
    modules["launch.events"].Shutdown = _Recorded
    modules["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    modules["launch_ros.actions"].Node = _Recorded
    modules["launch_ros.parameter_descriptions"].ParameterValue = _Recorded
    return modules


def _nodes(mode: str, monkeypatch) -> dict:
    """{executable: parameter list} of what the launch file starts with ``mode:=<mode>``."""
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {"__name__": "demo_launch"}
    exec(compile(LAUNCH_FILE.read_text(), str(LAUNCH_FILE), "exec"), namespace)
    description = namespace["generate_launch_description"]()
    context = types.SimpleNamespace(arguments={"mode": mode, "robot": "lwa4d"})
    actions = list(description.args[0])
    for action in list(actions):
        if type(action).__name__ == "OpaqueFunction":
            actions += action.kwargs["function"](context)
    return {a.kwargs["executable"]: a.kwargs.get("parameters", [])
            for a in actions if "executable" in getattr(a, "kwargs", {})}


def _given(parameters) -> dict:
    """The parameters given as values (the config files are paths)."""
    merged = {}
    for item in parameters:
        if isinstance(item, dict):
            merged.update(item)
    return merged


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_launch_file_leaves_the_priorities_to_the_nodes_and_turns_them_off_in_lockstep(
        mode, monkeypatch):
    nodes = _nodes(mode, monkeypatch)
    for name in ("sim_arm", "posture_controller", "recorder"):
        assert str(REPO / "config" / f"{name}.yaml") in nodes[name], nodes[name]
    assert "realtime_priority" not in _given(nodes["sim_arm"])
    for name in ("posture_controller", "recorder"):
        expected = LOCKSTEP_PARAMETERS if mode == "lockstep" else {}
        given = {k: v for k, v in _given(nodes[name]).items() if k == "realtime_priority"}
        assert given == expected, (name, mode, given)
