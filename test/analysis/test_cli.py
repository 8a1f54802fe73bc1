"""lwa4 analyze: table, metrics.json (strict JSON), comparison and non-empty figures; bad input
gives one line on stderr and exit 2, never a traceback."""

import json
import shutil
import subprocess
import sys

from PIL import Image

from lwa4_posture_control.app.cli import main

FIGURES = ["fig2_trajectory.png", "fig3_error_objective.png"]


def test_analyze_two_bags(bags, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["analyze", str(bags["minimize_force"]), str(bags["maximize_force"]),
                 "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=lambda c: 1 / 0)
    assert set(metrics) == {"minimize_force", "maximize_force", "comparison", "clamping_comparison"}
    assert list(metrics["clamping_comparison"]["against"]) == ["maximize_force"]
    assert metrics["comparison"]["runs"] == ["minimize_force", "maximize_force"]
    assert "speed-scaled samples (s < 1)" in printed   # the bags carry the appended names
    assert "max tip error [mm]" in printed and "uᵀJJᵀu minimize_force vs maximize_force" in printed
    names = FIGURES + [f"{kind}_{run}.{ext}" for run in ("minimize_force", "maximize_force")
                       for kind, ext in (("joints", "png"), ("fig4_postures", "png"),
                                         ("posture", "gif"))]
    for name in names:
        assert (out / name).stat().st_size > 5000, name
    gif = Image.open(out / "posture_minimize_force.gif")
    assert 2 <= gif.n_frames <= 60


def test_analyze_bad_inputs_one_line_exit_2(tmp_path):
    (tmp_path / "notabag").mkdir()
    for path in (tmp_path / "missing", tmp_path / "notabag"):
        proc = subprocess.run([sys.executable, "-m", "lwa4_posture_control.app.cli", "analyze",
                               str(path), "--out", str(tmp_path / "o"), "--no-figures"],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert proc.stderr.strip().splitlines()[-1].startswith("lwa4 analyze: error:")


def test_truncated_bag_without_metadata_gives_partial_analysis(bags, tmp_path, capsys):
    damaged = tmp_path / "killed"
    shutil.copytree(bags["minimize_force"], damaged)
    (damaged / "metadata.yaml").unlink()
    code = main(["analyze", str(damaged), "--out", str(tmp_path / "o"), "--no-gif"])
    printed = capsys.readouterr().out
    assert code == 0
    assert "warning: killed: killed: metadata.yaml missing" in printed


def test_table_shows_speed_limit_rows_only_when_recorded():
    from lwa4_posture_control.analysis.cli import format_table
    new = {"samples": 10, "speed_scaled_samples": 3, "task_over_speed_limit_samples": 0}
    old = {"samples": 10}
    table = format_table({"new": new, "old": old}, ["new", "old"])
    row = next(line for line in table.splitlines() if line.startswith("speed-scaled samples"))
    assert row.split()[-2:] == ["3", "-"]
    assert "task over speed limit samples" in table
    assert "speed-scaled" not in format_table({"old": old}, ["old"])
