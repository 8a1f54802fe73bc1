"""Offline closed loop controller ↔ simulator in one process (no ROS).

At control step k (t_k = k/rate): the control session (``session.py``, the same sequence as
the posture_controller node) reads the simulated state (q_k, q̇_k) and returns τ_k, and the
simulator integrates one control period holding τ_k. Row k of the log holds t_k, the state,
τ_k and the controller's diagnostics (copied as one ``ControlOutput.values`` row per step).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InvalidInput
from .config import ControllerConfig
from .control_output import output_layout
from .controller import PostureController, unit_direction
from .metrics import compare_force_runs, tracking_metrics
from .model import ArmModel, as_vector
from .session import ControlSession
from .simulator import ArmSimulator, physics_substeps

PAPER_Q0_DEG = (0.0, -25.0, 0.0, -35.0, 0.0, -10.0, 0.0)
PAPER_Q0 = tuple(np.deg2rad(PAPER_Q0_DEG).tolist())
PAPER_OBJECTIVES = ("minimize_force", "maximize_force")


@dataclass(frozen=True)
class ExperimentConfig:
    """One offline run: controller settings, control rate [Hz], duration [s], physics step [s],
    initial rest posture q0 [rad], fixed force direction u and joint friction [N·m·s/rad]."""

    controller: ControllerConfig = field(default_factory=lambda: ControllerConfig.from_parameters({}))
    rate: float = 1000.0
    duration: float = 20.0
    physics_dt: float = 1e-3
    q0: tuple = PAPER_Q0
    u: tuple = (1.0, 0.0, 0.0)
    friction: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise InvalidInput(f"rate must be > 0 Hz, got {self.rate}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InvalidInput(f"duration must be > 0 s, got {self.duration}")
        physics_substeps(1.0 / self.rate, self.physics_dt)

    @property
    def period(self) -> float:
        return 1.0 / self.rate


def preset(name: str, **overrides) -> ExperimentConfig:
    """``default`` (1 kHz, full compensation) or ``paper`` (100 Hz, gravity-only N_c)."""
    base = ControllerConfig.from_parameters({})
    if name == "default":
        cfg = ExperimentConfig(controller=base)
    elif name == "paper":
        cfg = ExperimentConfig(controller=base.with_changes(compensation="paper"), rate=100.0)
    else:
        raise InvalidInput(f"unknown preset {name!r}; accepted: default, paper")
    return replace(cfg, **overrides)


def run_experiment(config: ExperimentConfig, model: ArmModel | None = None, *,
                   controller: PostureController | None = None) -> dict:
    """Run the closed loop and return the log (DESIGN.md ``log.npz`` arrays plus extras).

    ``controller`` replaces the one built from ``config.controller`` (e.g. with a custom
    objective); the trajectory still comes from ``config.controller``.
    """
    model = model or ArmModel()
    q0 = as_vector(config.q0, model.n, "q0")
    # u fixed: the session's direction filter stays on its default, the experiment's u
    controller_config = config.controller.with_changes(default_direction=tuple(unit_direction(config.u)))
    session = ControlSession(model, controller_config, controller)
    sim = ArmSimulator(model, q0, dt=config.physics_dt, friction=config.friction)
    steps = int(round(config.duration * config.rate))
    layout = output_layout(model.n)
    rows = np.empty((steps, layout["size"]))   # ControlOutput.values of every step
    period = config.period
    for k in range(steps):
        t = k / config.rate   # exactly the stamp seconds of state k (k·1e9/rate ns)
        out = session.step(sim.q, sim.qd, t).output
        rows[k] = out.values
        sim.step(out.tau, period)
    log = {"t": np.arange(steps) / config.rate}
    for name, column in (("q", "q"), ("qd", "qd"), ("tau", "tau"), ("x", "x"),
                         ("x_desired", "x_desired"), ("u", "u"), ("objective", "objective"),
                         ("e_N", "subtask_error_norm"), ("force_measure", "force_measure"),
                         ("phi", "force_transmission_ratio"), ("effective_mass", "effective_mass"),
                         ("sigma_min", "sigma_min"), ("null_space_scale", "null_space_scale")):
        log[name] = rows[:, layout[column]].copy()
    log["saturated"] = rows[:, layout["saturated_count"]].astype(np.int16)
    log["task_exceeds_speed_limit"] = rows[:, layout["task_exceeds_speed_limit"]] != 0.0
    log["dt"] = np.float64(period)
    log["joint_names"] = np.array(model.joint_names)
    log["limit_violations"] = np.array([sim.violations.position, sim.violations.velocity,
                                        sim.violations.effort_clamped])
    return log


def log_metrics(log: dict, model: ArmModel) -> dict:
    """``tracking_metrics`` of an experiment log."""
    metrics = tracking_metrics(log["t"], log["q"], log["qd"], log["x"], log["x_desired"], log["e_N"],
                               log["objective"], log["force_measure"], model.limits)
    metrics["effective_mass_start_kg"] = float(log["effective_mass"][0])
    metrics["effective_mass_end_kg"] = float(log["effective_mass"][-1])
    metrics["min_sigma_min_m"] = float(log["sigma_min"].min())
    metrics["saturated_samples"] = int(np.count_nonzero(log["saturated"]))
    metrics["speed_scaled_samples"] = int(np.count_nonzero(log["null_space_scale"] < 1.0))
    metrics["task_over_speed_limit_samples"] = int(np.count_nonzero(log["task_exceeds_speed_limit"]))
    return metrics


def run_objectives(config: ExperimentConfig, objectives, out_dir: str | Path | None = None,
                   model: ArmModel | None = None) -> dict:
    """Run ``config`` once per objective; optionally write ``<out>/<objective>/log.npz`` and
    ``<out>/metrics.json``. Returns {objective: metrics} (+ ``comparison`` for min vs max)."""
    model = model or ArmModel()
    logs, metrics = {}, {}
    for name in objectives:
        cfg = replace(config, controller=config.controller.with_changes(objective=name))
        logs[name] = run_experiment(cfg, model)
        metrics[name] = log_metrics(logs[name], model)
    if "minimize_force" in logs and "maximize_force" in logs:
        a, b = logs["minimize_force"], logs["maximize_force"]
        metrics["comparison"] = compare_force_runs(a["t"], a["force_measure"], b["t"], b["force_measure"])
    if out_dir is not None:
        out = Path(out_dir)
        for name, log in logs.items():
            (out / name).mkdir(parents=True, exist_ok=True)
            np.savez_compressed(out / name / "log.npz", **log)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
