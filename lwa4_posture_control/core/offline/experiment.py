"""Offline closed loop controller ↔ simulator in one process (no ROS).

At control step k (t_k = k/rate): the control session (``session.py``, the same sequence as
the posture_controller node) reads the simulated state (q_k, q̇_k) and returns τ_k, and the
simulator integrates one control period holding τ_k. Row k of the log holds t_k, the state,
τ_k and the controller's diagnostics (copied as one ``ControlOutput.values`` row per step).

A person (``ExperimentConfig.human``: standing at X Y Z [m] in ``arm_base_link``, body region
``body_region``, default the controller's ``human_body_region``) is offered to the session at
every step as the nodes' ``/human/position`` would be: u follows them, and the contact
monitor's closest pair is logged (docs/design.md "Interface contract", ``CONTACT_LOG_KEYS``):
``contact_distance`` (m), ``contact_point``, ``body_point`` (N×3, m), ``contact_link`` (index
into ``contact_link_names``; −1 while no contact), ``reflected_mass`` (kg), ``approach_speed``,
``permissible_speed`` (m/s; controller-aware within pfl_distance), ``predicted_force`` (the
ISO/TS 15066 formula), ``predicted_force_controlled`` (with the controller in the loop,
core/safety/controlled_contact.py), ``force_limit`` (N), ``speed_ratio``,
``contact_penetrating``, ``clamping_force`` and ``clamping_force_limit`` (N: F_clamp at the
contact point under the effort limits and the region's F_s, ``safety/clamping.py``); scalars
``body_region``, ``safety_factor`` and ``pfl_distance`` [m] (the speed governor's settings).
Samples without a contact hold NaN. ``path_duration`` [s] sets the lap
time of the closed curve (None: the trajectory config's own).

Every log also holds ``speed_scaling`` (σ of the speed governor, ``governor.py``; 1 while it
is off) and ``path_time`` (τ [s], the trajectory's own time), one row per step; with the
governor (``speed_governor: iso_ts_15066``) also ``self_motion_scale`` (s) and
``predicted_approach_speed`` / ``speed_budget`` [m/s] (σa + s·b and safety_factor·v_max, NaN
while the governor is not limiting). ``governor_metrics`` gives the lap time (the first t
with τ ≥ one lap), min σ and the worst margin of the bound.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ...errors import InvalidInput
from ...interface import CONTACT_NAMES
from ..safety.body_model import load_body_model
from ..control.config import ControllerConfig, default_controller_parameters
from ..control.control_output import output_layout
from ..control.controller import PostureController, unit_direction
from ..control.force_direction import MAX_PERSON_COORDINATE
from ..safety.governor import BOUND_TOLERANCE, stop_time
from .metrics import (clamping_comparison, compare_force_runs, contact_maxima, speed_ratio,
                      tracking_metrics)
from ..robot.description import RobotDescription, RobotDescriptionError
from ..robot.model import ArmModel, as_vector
from ..control.session import ControlSession
from ..robot.simulator import ArmSimulator, physics_substeps

PAPER_Q0_DEG = (0.0, -25.0, 0.0, -35.0, 0.0, -10.0, 0.0)
PAPER_Q0 = tuple(np.deg2rad(PAPER_Q0_DEG).tolist())
PAPER_OBJECTIVES = ("minimize_force", "maximize_force")
PROGRESS_EVERY = 100   # steps between progress(t) calls of run_experiment
#: log.npz keys of the contact monitor, one row per step (with a person); see the module doc
CONTACT_LOG_KEYS = ("contact_distance", "contact_point", "body_point", "contact_link",
                    "reflected_mass", "approach_speed", "permissible_speed", "predicted_force",
                    "force_limit", "speed_ratio", "contact_penetrating", "predicted_force_controlled",
                    "clamping_force", "clamping_force_limit")
#: log.npz keys of the speed governor, one row per step (the last three only with it on)
GOVERNOR_LOG_KEYS = ("speed_scaling", "path_time", "self_motion_scale", "predicted_approach_speed",
                     "speed_budget")


def lap_duration(config: "ExperimentConfig") -> float | None:
    """One lap of the closed curve [s] (None for another trajectory type)."""
    if str(config.controller.trajectory.get("type", "closed_curve")) != "closed_curve":
        return None
    if config.path_duration is not None:
        return float(config.path_duration)
    return float(config.controller.trajectory.get("duration", 20.0))


def session_config(config: "ExperimentConfig") -> ControllerConfig:
    """The controller settings one run uses: u fixed to ``config.u`` (the default direction,
    followed while no person is known), the person's region and the lap time applied."""
    controller = config.controller.with_changes(default_direction=tuple(unit_direction(config.u)))
    if config.body_region is not None:
        controller = controller.with_changes(human_body_region=config.body_region)
    if config.path_duration is not None:
        controller = controller.with_changes(
            trajectory={**controller.trajectory, "duration": float(config.path_duration)})
    return controller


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
    #: a person standing at (X, Y, Z) [m] in arm_base_link; None: no person (the paper's run)
    human: tuple | None = None
    #: the person's body region (None: the controller's human_body_region)
    body_region: str | None = None
    #: one lap of the closed curve [s] (None: the trajectory config's own duration)
    path_duration: float | None = None

    def __post_init__(self):
        if self.human is not None:
            human = as_vector(self.human, 3, "human")
            if np.any(np.abs(human) > MAX_PERSON_COORDINATE):
                raise InvalidInput(f"human must be within {MAX_PERSON_COORDINATE:g} m, got {human.tolist()}")
            object.__setattr__(self, "human", tuple(human.tolist()))
        if self.path_duration is not None and not (np.isfinite(self.path_duration) and self.path_duration > 0):
            raise InvalidInput(f"path_duration must be > 0 s, got {self.path_duration}")
        if self.body_region is not None:
            load_body_model(self.controller.body_model_file).index(self.body_region)
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise InvalidInput(f"rate must be > 0 Hz, got {self.rate}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InvalidInput(f"duration must be > 0 s, got {self.duration}")
        physics_substeps(1.0 / self.rate, self.physics_dt)

    @property
    def period(self) -> float:
        return 1.0 / self.rate


def preset(name: str, robot: RobotDescription | None = None, **overrides) -> ExperimentConfig:
    """``default`` (1 kHz, full compensation) or ``paper`` (100 Hz, gravity-only N_c), for
    ``robot`` (a ``load_robot`` description: its q0, default direction, path and gains over
    the package's; None: the package's defaults, which are the LWA4D's)."""
    base = controller_defaults(robot)
    if name == "default":
        cfg = ExperimentConfig(controller=base)
    elif name == "paper":
        cfg = ExperimentConfig(controller=base.with_changes(compensation="paper"), rate=100.0)
    else:
        raise InvalidInput(f"unknown preset {name!r}; accepted: default, paper")
    if robot is not None:
        cfg = replace(cfg, q0=robot.q0, u=robot.scene.default_direction)
    return replace(cfg, **overrides)


def controller_defaults(robot: RobotDescription | None = None, params: dict | None = None
                        ) -> ControllerConfig:
    """The controller settings of ``robot`` (its ``controller_parameters`` over the package's
    defaults) with ``params`` (flat posture_controller parameters, e.g. a ``--params`` file's)
    over them; a bad value of the robot's is refused naming its file."""
    robot_params = {} if robot is None else robot.controller_parameters()
    if robot_params:
        try:
            ControllerConfig.from_parameters(robot_params)
        except InvalidInput as exc:
            raise RobotDescriptionError(f"robot {robot.name} ({robot.source}): controller: "
                                        f"{' '.join(str(exc).split())}") from None
    return ControllerConfig.from_parameters({**robot_params, **(params or {})})


def run_experiment(config: ExperimentConfig, model: ArmModel | None = None, *,
                   controller: PostureController | None = None, progress=None) -> dict:
    """Run the closed loop and return the log (docs/design.md ``log.npz`` arrays plus extras).

    ``controller`` replaces the one built from ``config.controller`` (e.g. with a custom
    objective); the trajectory still comes from ``config.controller``. ``progress(t)`` (if
    given) is called with the simulated time t [s] every ``PROGRESS_EVERY`` steps.
    """
    model = model or ArmModel()
    q0 = as_vector(config.q0, model.n, "q0")
    # without a person u stays fixed: the session's direction filter keeps its default, config.u
    controller_config = session_config(config)
    session = ControlSession(model, controller_config, controller)
    human = None if config.human is None else np.array(config.human)
    contacts = None if human is None else np.full((int(round(config.duration * config.rate)),
                                                   len(CONTACT_NAMES)), np.nan)
    penetrating = None if human is None else np.zeros(contacts.shape[0], dtype=bool)
    sim = ArmSimulator(model, q0, dt=config.physics_dt, friction=config.friction)
    steps = int(round(config.duration * config.rate))
    layout = output_layout(model.n)
    rows = np.empty((steps, layout["size"]))   # ControlOutput.values of every step
    governor_rows = np.full((steps, len(GOVERNOR_LOG_KEYS)), np.nan)
    period = config.period
    for k in range(steps):
        t = k / config.rate   # exactly the stamp seconds of state k (k·1e9/rate ns)
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(t)
        step = session.step(sim.q, sim.qd, t, human=human)
        out = step.output
        rows[k] = out.values
        governor_rows[k, 0], governor_rows[k, 1] = step.speed_scaling, step.path_time
        if step.governor is not None:
            g = step.governor
            governor_rows[k, 2:] = (g.self_motion_scale, g.predicted_approach_speed, g.speed_budget)
        if step.contact is not None:
            contacts[k] = step.contact.values
            penetrating[k] = step.contact.penetrating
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
    for i, key in enumerate(GOVERNOR_LOG_KEYS[:2] if controller_config.speed_governor == "off"
                            else GOVERNOR_LOG_KEYS):
        log[key] = governor_rows[:, i].copy()
    log["dt"] = np.float64(period)
    log["joint_names"] = np.array(model.joint_names)
    log["robot"], log["base_frame"] = np.array(model.name), np.array(model.base_frame)
    log["tip_frame"] = np.array(model.tip_frame)
    log["limit_violations"] = np.array([sim.violations.position, sim.violations.velocity,
                                        sim.violations.effort_clamped])
    if human is not None:
        log.update(contact_log(contacts, penetrating, session))
        log["human"] = human
    return log


def contact_log(contacts: np.ndarray, penetrating: np.ndarray, session: ControlSession) -> dict:
    """The ``CONTACT_LOG_KEYS`` arrays (+ scalars) from rows of ``Contact.values``."""
    column = {name: i for i, name in enumerate(CONTACT_NAMES)}
    log = {"contact_distance": contacts[:, column["distance"]].copy(),
           "contact_point": contacts[:, column["contact_point_x"]:column["contact_point_z"] + 1].copy(),
           "body_point": contacts[:, column["body_point_x"]:column["body_point_z"] + 1].copy(),
           "contact_link": np.nan_to_num(contacts[:, column["contact_link"]], nan=-1).astype(np.int16),
           "contact_link_names": np.array(session.contact_monitor.link_names),
           "contact_penetrating": penetrating}
    for name in ("reflected_mass", "approach_speed", "permissible_speed", "predicted_force",
                 "force_limit", "speed_ratio", "predicted_force_controlled", "clamping_force",
                 "clamping_force_limit"):
        log[name] = contacts[:, column[name]].copy()
    log["body_region"] = np.array(session.config.human_body_region)
    log["safety_factor"] = np.float64(session.config.safety_factor)
    log["pfl_distance"] = np.float64(session.config.pfl_distance)
    return log


def _pfl_distance(log: dict) -> float:
    """The run's pfl_distance [m]: logged, or the controller's default for older logs."""
    if "pfl_distance" in log:
        return float(log["pfl_distance"])
    return float(default_controller_parameters()["pfl_distance"])


def contact_metrics(log: dict) -> dict:
    """Per-run contact figures (the sweep's columns, docs/sweep.md, among them) of a log with a person:
    the ISO maxima within pfl_distance with their clearance (``metrics.contact_maxima``:
    ``max_speed_ratio_near``, ``max_predicted_force_near_N``, ``max_clamping_force_near_N``),
    the all-samples ones beside them (``max_speed_ratio``, ``max_predicted_force_N``,
    ``max_clamping_force_N``) and F_clamp at the closest approach."""
    distance, ratio = log["contact_distance"], log["speed_ratio"]
    if not np.isfinite(distance).any():
        return {"contact_samples": 0}
    closest = int(np.nanargmin(distance))
    link = int(log["contact_link"][closest])
    dt = float(log["dt"])
    columns = {"speed_ratio": (ratio, ""), "predicted_force": (log["predicted_force"], "_N"),
               # logs from before the controller-aware prediction: the ISO value (κ = 1)
               "predicted_force_controlled": (log.get("predicted_force_controlled",
                                                      log["predicted_force"]), "_N")}
    clamping = {}
    if "clamping_force" in log:
        columns["clamping_force"] = (log["clamping_force"], "_N")
        clamping = {"clamping_force_at_min_distance_N": float(log["clamping_force"][closest]),
                    "clamping_force_limit_N": float(np.nanmax(log["clamping_force_limit"]))}
    pfl_distance = _pfl_distance(log)
    return {**contact_maxima(distance, pfl_distance, columns), **clamping,
            "contact_samples": int(np.count_nonzero(np.isfinite(distance))),
            "min_distance_m": float(np.nanmin(distance)),
            "closest_link": str(log["contact_link_names"][link]) if link >= 0 else "",
            "body_region": str(log["body_region"]),
            "min_permissible_speed": float(np.nanmin(log["permissible_speed"])),
            "min_reflected_mass_kg": float(np.nanmin(log["reflected_mass"])),
            "max_approach_speed": float(np.nanmax(log["approach_speed"])),
            "time_speed_ratio_above_1_s": float(np.count_nonzero(ratio > 1.0) * dt),
            "force_limit_N": float(np.nanmax(log["force_limit"])),
            "penetrating_samples": int(np.count_nonzero(log["contact_penetrating"]))}


def governor_metrics(log: dict, lap: float) -> dict:
    """The speed governor's figures of a log: ``lap_time_s`` (first t with τ ≥ ``lap`` [s];
    NaN if the run ends first), ``min_speed_scaling``, and where the governor acts (the person
    within pfl_distance: ``speed_budget`` finite; ``time_within_pfl_distance_s``): the bound
    v_c ≤ safety_factor·v_max checked on the simulated
    approach speed, as the worst margin [m/s] and ratio v_c/(safety_factor·v_max) over all
    such samples and over the settled ones (from ``stop_time()`` after each entry on);
    ``bound_held``: the settled ratio within ``BOUND_TOLERANCE`` of 1 and v_c ≤ v_max at every
    sample within pfl_distance."""
    t, path_time = log["t"], log["path_time"]
    reached = np.flatnonzero(path_time >= lap - 1e-9)
    result = {"lap_time_s": float(t[reached[0]]) if reached.size else float("nan"),
              "min_speed_scaling": float(np.min(log["speed_scaling"])),
              "end_path_time_s": float(path_time[-1])}
    budget = log.get("speed_budget")
    if budget is None or "approach_speed" not in log:
        return result
    limited = np.isfinite(budget)
    result["time_within_pfl_distance_s"] = float(np.count_nonzero(limited) * log["dt"])
    if not limited.any():
        return result
    entries = np.flatnonzero(limited & ~np.concatenate(([False], limited[:-1])))
    settled = limited.copy()
    for k in entries:
        settled[k:k + int(round(stop_time() / float(log["dt"])))] = False
    v_c = log["approach_speed"]
    for name, mask in (("", limited), ("settled_", settled)):
        if mask.any():
            result[f"bound_worst_margin_{name}m_s"] = float(np.min(budget[mask] - v_c[mask]))
            result[f"bound_max_ratio_{name.rstrip('_') or 'all'}"] = float(np.max(speed_ratio(v_c[mask],
                                                                                       budget[mask])))
    near = np.nan_to_num(log["contact_distance"], nan=np.inf) <= _pfl_distance(log)
    # the two claims of docs/clamping.md: v_c ≤ safety_factor·v_max once settled (within the tolerance of
    # the controller's tracking) and v_c ≤ v_max at every sample within pfl_distance
    result["bound_held"] = bool(result.get("bound_max_ratio_settled", 0.0) <= 1.0 + BOUND_TOLERANCE
                                and not np.any(log["speed_ratio"][near] > 1.0))
    return result


def lap_comparison(metrics: dict, baseline: str = "none") -> dict:
    """Lap time of each objective against ``baseline``'s (same governor and person): ratio
    baseline/objective and how much sooner [%] the objective completes the lap."""
    base = metrics.get(baseline, {}).get("lap_time_s", float("nan"))
    result = {"baseline": baseline, "baseline_lap_time_s": base}
    for name, m in metrics.items():
        if name == baseline or not isinstance(m, dict) or "lap_time_s" not in m:
            continue
        lap = m["lap_time_s"]
        result[name] = {"lap_time_s": lap, "lap_time_ratio": base / lap,
                        "percent_sooner": 100.0 * (base - lap) / base}
    return result


def log_metrics(log: dict, model: ArmModel, lap: float | None = None) -> dict:
    """``tracking_metrics`` of an experiment log (+ ``governor_metrics`` for a lap of ``lap`` s)."""
    metrics = tracking_metrics(log["t"], log["q"], log["qd"], log["x"], log["x_desired"], log["e_N"],
                               log["objective"], log["force_measure"], model.limits)
    metrics["effective_mass_start_kg"] = float(log["effective_mass"][0])
    metrics["effective_mass_end_kg"] = float(log["effective_mass"][-1])
    metrics["min_sigma_min_m"] = float(log["sigma_min"].min())
    metrics["saturated_samples"] = int(np.count_nonzero(log["saturated"]))
    metrics["speed_scaled_samples"] = int(np.count_nonzero(log["null_space_scale"] < 1.0))
    metrics["task_over_speed_limit_samples"] = int(np.count_nonzero(log["task_exceeds_speed_limit"]))
    if "contact_distance" in log:
        metrics.update(contact_metrics(log))
    if "path_time" in log and lap is not None:
        metrics.update(governor_metrics(log, lap))
    return metrics


def run_objectives(config: ExperimentConfig, objectives, out_dir: str | Path | None = None,
                   model: ArmModel | None = None, progress=None) -> dict:
    """Run ``config`` once per objective; optionally write ``<out>/<objective>/log.npz`` and
    ``<out>/metrics.json``. Returns {objective: metrics} (+ ``comparison`` for min vs max,
    ``lap_comparison`` with the governor, ``clamping_comparison``: F_clamp of
    ``minimize_force`` against ``none`` and ``maximize_force``, ``metrics.clamping_comparison``).
    ``progress(objective, t)`` (if given) reports each run's simulated time t [s]."""
    model = model or ArmModel()
    logs, metrics = {}, {}
    for name in objectives:
        cfg = replace(config, controller=config.controller.with_changes(objective=name))
        logs[name] = run_experiment(cfg, model, progress=None if progress is None else
                                    (lambda t, name=name: progress(name, t)))
        metrics[name] = log_metrics(logs[name], model, lap_duration(cfg))
    if "minimize_force" in logs and "maximize_force" in logs:
        a, b = logs["minimize_force"], logs["maximize_force"]
        metrics["comparison"] = compare_force_runs(a["t"], a["force_measure"], b["t"], b["force_measure"])
    if config.controller.speed_governor != "off" and "none" in logs and len(logs) > 1:
        metrics["lap_comparison"] = lap_comparison(metrics)
    clamping = clamping_comparison({name: (log["path_time"], log["clamping_force"])
                                    for name, log in logs.items() if "clamping_force" in log})
    if clamping is not None:
        metrics["clamping_comparison"] = clamping
    if out_dir is not None:
        out = Path(out_dir)
        for name, log in logs.items():
            (out / name).mkdir(parents=True, exist_ok=True)
            np.savez_compressed(out / name / "log.npz", **log)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
