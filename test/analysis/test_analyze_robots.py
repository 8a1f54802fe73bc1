"""``lwa4 analyze`` per arm: the robot comes from the bag's /robot_description (sim_arm
annotates the URDF with its description), or from --robot; the metrics then equal the
offline runner's of the same run on that arm."""

import io
import json

import numpy as np
import pytest

from lwa4_posture_control.analysis.cli import analyze
from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.app import cli
from lwa4_posture_control.core.offline.experiment import log_metrics, preset, run_experiment
from lwa4_posture_control.core.robot.description import load_robot, package_share

KEYS = ("max_tip_error_m", "rms_tip_error_m", "objective_start", "objective_end",
        "max_speed_fraction")


@pytest.fixture(scope="module")
def panda_run(tmp_path_factory):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    robot = load_robot("panda")
    model = robot.build_model()
    log = run_experiment(preset("default", robot, duration=0.5), model)
    root = tmp_path_factory.mktemp("panda_bags")
    annotated, plain = root / "annotated" / "bag", root / "plain" / "bag"
    write_log_bag(log, annotated, robot_description=robot.annotated_urdf())
    write_log_bag(log, plain, robot_description=robot.model_file.read_text())
    return robot, model, log, annotated, plain


def _metrics(bag, out, robot=None):
    result = analyze([bag], out, figures=False, gif=False, stream=io.StringIO(), robot=robot)
    return next(iter(result["metrics"].values()))


def test_the_bag_names_its_robot(panda_run, tmp_path):
    robot, model, log, annotated, _ = panda_run
    metrics = _metrics(annotated, tmp_path)
    reference = log_metrics(log, model)
    for key in KEYS:
        np.testing.assert_allclose(metrics[key], reference[key], rtol=1e-12, err_msg=key)
    assert not any("differs from the packaged URDF" in w for w in metrics["warnings"])


def test_robot_option_reads_a_bag_without_the_description(panda_run, tmp_path, capsys):
    robot, model, log, _, plain = panda_run
    metrics = _metrics(plain, tmp_path / "a", robot)
    reference = log_metrics(log, model)
    for key in KEYS:
        np.testing.assert_allclose(metrics[key], reference[key], rtol=1e-12, err_msg=key)
    # the command line: --robot panda, metrics.json written
    assert cli.main(["analyze", str(plain), "--robot", "panda", "--out", str(tmp_path / "b"),
                     "--no-figures"]) == 0
    written = json.loads((tmp_path / "b" / "metrics.json").read_text())
    run = next(v for k, v in written.items() if isinstance(v, dict) and "max_tip_error_m" in v)
    assert run["max_tip_error_m"] == pytest.approx(reference["max_tip_error_m"], rel=1e-12)


def test_an_lwa4d_bag_with_its_description_is_analysed_as_before(tmp_path):
    robot = load_robot("lwa4d")
    model = robot.build_model()
    log = run_experiment(preset("default", duration=0.3), model)
    bags = {}
    for name, text in (("annotated", robot.annotated_urdf()),
                       ("plain", robot.model_file.read_text())):
        bags[name] = tmp_path / name / "bag"
        write_log_bag(log, bags[name], robot_description=text)
    annotated, plain = (_metrics(bags[n], tmp_path / f"out_{n}") for n in ("annotated", "plain"))
    for key in KEYS:
        assert annotated[key] == plain[key], key
    assert annotated["warnings"] == plain["warnings"]
