"""Bags made WITHOUT the ROS nodes: offline runs (core.offline.experiment) written as bags."""

from dataclasses import replace

import pytest

from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.core.offline.experiment import preset, run_experiment
from lwa4_posture_control.core.robot.model import ArmModel

HUMAN = (-0.2, 0.3, 0.6)


@pytest.fixture(scope="session")
def model():
    return ArmModel()


@pytest.fixture(scope="session")
def offline_logs(model):
    """1 s offline runs of the default preset, minimisation and maximisation."""
    logs = {}
    for objective in ("minimize_force", "maximize_force"):
        cfg = preset("default", duration=1.0)
        cfg = replace(cfg, controller=cfg.controller.with_changes(objective=objective))
        logs[objective] = run_experiment(cfg, model)
    return logs


@pytest.fixture(scope="session")
def bags(offline_logs, tmp_path_factory):
    """{objective: bag path} laid out as `lwa4 demo` does (<dir>/<objective>/bag)."""
    root = tmp_path_factory.mktemp("bags")
    paths = {}
    for objective, log in offline_logs.items():
        paths[objective] = root / objective / "bag"
        write_log_bag(log, paths[objective], human_position=HUMAN)
    return paths
