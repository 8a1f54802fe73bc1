"""Safety maps from a synthetic results table with known values: each cell lands where its
person stood, the comparison matches a direct count, failed rows are blank, not zero."""

import math

import numpy as np

from lwa4_posture_control.core.robot.description import DEFAULT_ROBOT, load_robot
from lwa4_posture_control.sweep import figures
from lwa4_posture_control.sweep.scenario import failed_row
from lwa4_posture_control.sweep.spec import parse_spec
from lwa4_posture_control.sweep.store import rows_to_table

DOC = {"objectives": ["none", "minimize_force"],
       "human": {"body_region": "hands_fingers", "x": [-0.6, -0.2, 0.4], "y": [0.0, 0.3],
                 "z": [0.5, 1.0]}}


def _v_max(objective, x, y, z):
    """A made-up but position-dependent field; minimize_force is higher where x > 0."""
    base = 1.0 + x + 2 * y + 0.1 * z
    return base + (0.05 if objective == "minimize_force" and x > 0 else -0.01)


def _table(failed=()):
    rows = []
    for settings in parse_spec(DOC).scenarios():
        row = failed_row(settings, "RuntimeError: x")
        key = (settings["objective"], settings["human_x"], settings["human_y"], settings["human_z"])
        if key not in failed:
            row.update(status="ok", error="", min_permissible_speed=_v_max(*key),
                       max_speed_ratio=0.5, max_speed_ratio_near=0.4, completion_time_s=20.0)
        rows.append(row)
    return rows_to_table(rows)


def test_each_cell_holds_the_value_of_its_position_and_failures_stay_blank():
    failed = {("none", 0.4, 0.3, 1.0)}
    columns = figures._columns(_table(failed))
    xs, ys = [-0.6, -0.2, 0.4], [0.0, 0.3]
    for objective in DOC["objectives"]:
        for z in (0.5, 1.0):
            grid = figures.grid_values(columns, objective, "min_permissible_speed", xs, ys, z)
            assert grid.shape == (len(ys), len(xs))
            for iy, y in enumerate(ys):
                for ix, x in enumerate(xs):
                    if (objective, x, y, z) in failed:
                        assert math.isnan(grid[iy, ix])
                    else:
                        assert grid[iy, ix] == _v_max(objective, x, y, z)


def test_the_comparison_counts_the_positions_where_the_objective_is_higher():
    failed = {("none", 0.4, 0.3, 1.0)}
    result = figures.comparison(_table(failed), "none", "minimize_force")
    pairs = [(x, y, z) for x in (-0.6, -0.2, 0.4) for y in (0.0, 0.3) for z in (0.5, 1.0)
             if ("none", x, y, z) not in failed]
    gains = [_v_max("minimize_force", *p) - _v_max("none", *p) for p in pairs]
    relative = [g / _v_max("none", *p) for g, p in zip(gains, pairs)]
    assert result["positions"] == len(pairs) == 11
    assert result["share_higher"] == sum(g > 0 for g in gains) / len(gains)
    assert result["median_gain"] == float(np.median(gains))
    assert result["median_relative_gain"] == float(np.median(relative))
    line = figures.summary_line(_table(failed), "none", "minimize_force")
    assert f"at {100 * 3 / 11:.0f} % of 11 positions" in line
    assert result["share_lower"] == sum(g < 0 for g in gains) / len(gains)


def test_the_lap_time_line_counts_shorter_laps():
    rows = _table().to_pylist()
    for row in rows:   # minimize_force 0.5 s faster where y > 0, 1 s slower elsewhere
        if row["objective"] == "minimize_force":
            row["completion_time_s"] = 19.5 if row["human_y"] > 0 else 21.0
    line = figures.lap_time_line(rows_to_table(rows), "none", "minimize_force")
    assert line == ("lap time, minimize_force vs none: shorter at 50 % of 12 positions, "
                    f"median change {np.median([-0.5] * 6 + [1.0] * 6):+.3f} s (+1.2 %)")


def test_no_permissible_speed_gives_an_honest_summary_and_blank_maps(tmp_path):
    rows = [failed_row(s, "RuntimeError: x") for s in parse_spec(DOC).scenarios()]
    table = rows_to_table(rows)
    assert "no permissible speeds to compare" in figures.summary_line(table, "none", "minimize_force")
    paths = figures.make_figures(table, DOC["objectives"], tmp_path)
    assert len(paths) == 5 and all(p.stat().st_size > 1000 for p in paths)


def test_the_maps_are_written(tmp_path):
    paths = figures.make_figures(_table(), DOC["objectives"], tmp_path)
    assert sorted(p.name for p in paths) == sorted(
        ["map_min_permissible_speed.png", "map_max_speed_ratio_near.png", "map_max_speed_ratio.png",
         "map_completion_time_s.png",
         "difference_min_permissible_speed.png"])


def test_the_axes_name_the_robots_base_frame(tmp_path, monkeypatch):
    labels = []
    close = figures.plt.close

    def keep_labels(figure):
        labels.extend((ax.get_xlabel(), ax.get_ylabel()) for ax in figure.axes if ax.get_xlabel())
        close(figure)

    monkeypatch.setattr(figures.plt, "close", keep_labels)
    figures.make_figures(_table(), DOC["objectives"], tmp_path, base_frame="panda_link0")
    assert labels and set(labels) == {("person x [m] (panda_link0)", "person y [m] (panda_link0)")}
    # without a frame: the default robot's
    assert figures.DEFAULT_BASE_FRAME == load_robot(DEFAULT_ROBOT, check=False).base_frame
