"""ROS-free core: the arm model, the controller, contact safety and the offline runner.

Subpackages, from the top (``offline`` runs ``control``; ``control`` and ``safety`` use each
other's leaf modules, no module imports back into its importer: test/test_architecture.py):

- ``offline``   the closed loop in one process (``run_experiment``), run metrics, kernel warm-up
- ``control``   the posture controller, paper eq. (2)–(4), its objectives and one cycle's session
- ``safety``    closest point and reflected mass, the ISO/TS 15066 body model, the speed governor
- ``robot``     the Pinocchio model and per-cycle state, joint limits, the simulator
- ``numerics``  the kernel compiler (numba), small linear algebra, the damped pseudo-inverse

The names users import are re-exported here (``from lwa4_posture_control.core import
ArmModel``); they load on first use, so importing one kernel module stays cheap. The API is
documented in docs/design.md.
"""

from importlib import import_module

_PUBLIC = {
    "ArmModel": "robot.model",
    "ArmState": "robot.model",
    "ArmSimulator": "robot.simulator",
    "PostureController": "control.controller",
    "Gains": "control.controller",
    "ControlOutput": "control.control_output",
    "ControllerConfig": "control.config",
    "ControlSession": "control.session",
    "OBJECTIVES": "control.objectives",
    "make_objective": "control.objectives",
    "Trajectory": "control.trajectory",
    "make_trajectory": "control.trajectory",
    "ForceDirection": "control.force_direction",
    "BodyModel": "safety.body_model",
    "load_body_model": "safety.body_model",
    "BodyPoints": "safety.body_points",
    "ContactMonitor": "safety.contact",
    "GovernorSettings": "safety.governor",
    "SpeedGovernor": "safety.governor",
    "PersonInput": "safety.person",
    "FixedPosition": "safety.person_path",
    "WalkingPerson": "safety.person_path",
    "ExperimentConfig": "offline.experiment",
    "preset": "offline.experiment",
    "run_experiment": "offline.experiment",
    "run_objectives": "offline.experiment",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    """Load a public name's module on first access (PEP 562)."""
    if name not in _PUBLIC:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_PUBLIC[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
