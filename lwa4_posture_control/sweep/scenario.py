"""One scenario of a sweep: its ``ExperimentConfig`` and its result row.

``experiment_config`` is the only place where scenario settings meet the core's
configuration, so a new core setting is wired here and nowhere else. ``run_scenario`` is a
pure function of the settings (same settings, same row bit for bit, except ``wall_s``), which
is what lets Dask re-run a scenario lost with its worker and lets a sweep resume.
"""

from __future__ import annotations

import functools
import json
import math
import time
from dataclasses import replace

from ..core.control.config import ControllerConfig
from ..core.offline.experiment import (ExperimentConfig, controller_defaults, lap_duration,
                                       log_metrics, preset, run_experiment)
from ..core.robot.description import DEFAULT_ROBOT, load_robot
from ..core.robot.model import ArmModel
from .spec import scenario_id

#: Result columns of the interface contract (docs/sweep.md) (besides the settings, ``scenario_id``, ``status``
#: and ``error``), then extras; all float64, each the ``lwa4 experiment`` metrics.json value
#: of the same settings (NaN where a run has none, e.g. no contact ever computed).
CONTRACT_METRICS = ("max_tip_error_m", "min_distance_m", "min_permissible_speed",
                    "max_speed_ratio", "completion_time_s", "wall_s")
EXTRA_METRICS = ("rms_tip_error_m", "max_speed_fraction", "force_measure_end",
                 "effective_mass_end_kg", "min_speed_scaling", "min_reflected_mass_kg",
                 "max_predicted_force_N", "time_speed_ratio_above_1_s",
                 # the ISO maxima within pfl_distance, at their clearance [m] (the all-samples
                 # max_speed_ratio and max_predicted_force_N above are the secondary figures)
                 "max_speed_ratio_near", "clearance_at_max_speed_ratio_near_m",
                 "max_predicted_force_near_N", "clearance_at_max_predicted_force_near_m",
                 "max_clamping_force_N", "max_clamping_force_near_N", "clamping_force_limit_N",
                 # the bound (1.0 held / 0.0 exceeded, docs/clamping.md; NaN without the governor)
                 "bound_max_ratio_settled", "bound_held")
METRICS = CONTRACT_METRICS + EXTRA_METRICS
#: result column -> metrics.json key, where the names differ
_METRICS_KEYS = {"completion_time_s": "lap_time_s"}


def experiment_config(settings: dict) -> ExperimentConfig:
    """The offline experiment of one scenario: what ``lwa4 experiment --objective O
    --duration D --rate R [--params FILE] --human X Y Z --body-region B --path-duration P
    --objective-point . --governor .`` builds (the default preset with these settings)."""
    robot = settings.get("robot", DEFAULT_ROBOT)
    controller = _controller_config(settings["controller_params"], robot).with_changes(
        objective=settings["objective"], objective_point=settings["objective_point"],
        speed_governor=settings["governor"])
    return replace(_default_preset(robot), duration=settings["duration"], rate=settings["rate"],
                   controller=controller,
                   human=(settings["human_x"], settings["human_y"], settings["human_z"]),
                   body_region=settings["body_region"], path_duration=settings["path_duration"])


# Building a ControllerConfig reads several YAML files (~50 ms on the loaded VM): once per
# process and parameter set, not once per scenario. Both are frozen dataclasses.
@functools.lru_cache(maxsize=4)
def _robot(name: str):
    return load_robot(name)


@functools.lru_cache(maxsize=4)
def _default_preset(robot: str = DEFAULT_ROBOT) -> ExperimentConfig:
    return preset("default", None if robot == DEFAULT_ROBOT else _robot(robot))


@functools.lru_cache(maxsize=8)
def _controller_config(params_json: str, robot: str = DEFAULT_ROBOT) -> ControllerConfig:
    return controller_defaults(None if robot == DEFAULT_ROBOT else _robot(robot),
                               json.loads(params_json) if params_json else {})


@functools.lru_cache(maxsize=4)
def _model(robot: str = DEFAULT_ROBOT) -> ArmModel:
    return _robot(robot).build_model()   # one per process and robot: building it parses the URDF


def run_scenario(settings: dict) -> dict:
    """Run one scenario and return its row: settings, ``scenario_id``, ``status`` "ok", an
    empty ``error`` and ``METRICS``. Exceptions propagate (``scenario_task`` records them)."""
    started = time.perf_counter()
    model = _model(settings.get("robot", DEFAULT_ROBOT))
    config = experiment_config(settings)
    metrics = log_metrics(run_experiment(config, model), model, lap_duration(config))
    row = {"scenario_id": scenario_id(settings), "robot": DEFAULT_ROBOT, **settings, "status": "ok",
           "error": ""}
    for column in METRICS:
        row[column] = float(metrics.get(_METRICS_KEYS.get(column, column), math.nan))
    row["wall_s"] = time.perf_counter() - started
    return row


def scenario_task(settings: dict, run=None) -> dict:
    """What a Dask worker runs: ``run(settings)`` (default ``run_scenario``), or on any
    exception the ``failed_row`` naming it (so one bad scenario never stops the sweep)."""
    try:
        return (run or run_scenario)(settings)
    except Exception as exc:
        return failed_row(settings, describe_error(exc))


def describe_error(exc: BaseException) -> str:
    """``"<ExceptionType>: <first line of the message>"``."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def failed_row(settings: dict, error: str) -> dict:
    """The row of a scenario that raised (or whose worker was lost): NaN metrics."""
    return {"scenario_id": scenario_id(settings), "robot": DEFAULT_ROBOT, **settings, "status": "failed",
            "error": error, **{name: math.nan for name in METRICS}}
