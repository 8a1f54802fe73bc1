"""Safety maps from a sweep's results: heat maps over the person's position and the
comparison between objectives.

- ``map_<metric>.png`` for min v_max [m/s], max speed ratio v_c/v_max within pfl_distance
  (where a contact can follow) and over all samples, and lap time [s]: one
  row per objective, one column per person height z, cells over the person's x–y [m].
- ``difference_min_permissible_speed.png``: v_max(objective) − v_max(reference) per position,
  reference = the first objective of the scenario file; > 0 where the self-motion lets the arm
  move faster toward the person at the same ISO/TS 15066 limit (helps), < 0 where it hurts.
- ``summary_line``: the share of positions where an objective allows a higher v_max than the
  reference, and the median gain (m/s and %), over positions where both runs have a value;
  ``lap_time_line`` the same for the lap time (shorter is better).

Failed scenarios and columns without a source in this build are NaN: blank cells, not zeros.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the file-only backend)
import numpy as np  # noqa: E402

#: (column, title, colour map); "lower is worse" for v_max, "higher is worse" for the others.
MAPPED = (("min_permissible_speed", "min permissible speed v_max [m/s]", "viridis"),
          ("max_speed_ratio_near", "max speed ratio v_c / v_max within pfl_distance", "magma"),
          ("max_speed_ratio", "max speed ratio v_c / v_max, all samples", "magma"),
          ("completion_time_s", "lap time [s]", "cividis"))
DIFFERENCE_COLUMN = "min_permissible_speed"
DEFAULT_BASE_FRAME = "arm_base_link"      # the default robot's (lwa4d); make_figures takes the robot's


def _columns(table) -> dict:
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def grid_values(columns: dict, objective: str, column: str, xs, ys, z) -> np.ndarray:
    """``column`` of the ok rows of ``objective`` at height z as a (len(ys), len(xs)) array,
    NaN where there is no ok row."""
    values = np.full((len(ys), len(xs)), np.nan)
    chosen = ((columns["objective"] == objective) & (columns["human_z"] == z)
              & (columns["status"] == "ok"))
    x_index = {x: i for i, x in enumerate(xs)}
    y_index = {y: i for i, y in enumerate(ys)}
    for x, y, value in zip(columns["human_x"][chosen], columns["human_y"][chosen],
                           columns[column][chosen]):
        values[y_index[y], x_index[x]] = value
    return values


def comparison(table, reference: str, objective: str, column: str = DIFFERENCE_COLUMN) -> dict:
    """Paired positions where both objectives have a finite ``column``: count, shares where
    ``objective`` is higher and lower, median gain (objective − reference) and median
    relative gain."""
    columns = _columns(table)
    paired = {}
    for name in (reference, objective):
        chosen = (columns["objective"] == name) & (columns["status"] == "ok")
        for x, y, z, value in zip(columns["human_x"][chosen], columns["human_y"][chosen],
                                  columns["human_z"][chosen], columns[column][chosen]):
            paired.setdefault((x, y, z), {})[name] = value
    pairs = np.array([(v[reference], v[objective]) for v in paired.values()
                      if len(v) == 2 and np.isfinite([v[reference], v[objective]]).all()])
    if pairs.size == 0:
        return {"positions": 0, "share_higher": math.nan, "share_lower": math.nan,
                "median_gain": math.nan, "median_relative_gain": math.nan}
    base, other = pairs[:, 0], pairs[:, 1]
    relative = (other - base)[base > 0] / base[base > 0]
    return {"positions": int(len(pairs)), "share_higher": float(np.mean(other > base)),
            "share_lower": float(np.mean(other < base)),
            "median_gain": float(np.median(other - base)),
            "median_relative_gain": float(np.median(relative)) if relative.size else math.nan}


def summary_line(table, reference: str, objective: str) -> str:
    """One line: where ``objective`` allows a higher v_max than ``reference``, and by how much."""
    result = comparison(table, reference, objective)
    if result["positions"] == 0:
        return (f"{objective} vs {reference}: no permissible speeds to compare (no ok row has "
                "min_permissible_speed; this build's runner may have no contact monitor)")
    return (f"{objective} vs {reference}: higher permissible speed at "
            f"{100 * result['share_higher']:.0f} % of {result['positions']} positions, "
            f"median gain {result['median_gain']:+.3f} m/s "
            f"({100 * result['median_relative_gain']:+.1f} %)")


def bound_line(table, objective: str) -> str:
    """One line: in how many ok scenarios of ``objective`` the governor's bound held
    (``bound_held``: v_c ≤ safety_factor·v_max settled, v_c ≤ v_max within pfl_distance), and
    the largest v_c/v_max within pfl_distance with its clearance."""
    columns = _columns(table)
    chosen = (columns["objective"] == objective) & (columns["status"] == "ok")
    held = columns["bound_held"][chosen] if "bound_held" in columns else np.array([])
    held = held[np.isfinite(held)]
    if not held.size:
        return f"bound, {objective}: no scenario with the governor acting near the person"
    ratio = columns["max_speed_ratio_near"][chosen]
    k = int(np.nanargmax(ratio)) if np.isfinite(ratio).any() else None
    worst = ("" if k is None else f"; max v_c/v_max within pfl_distance {ratio[k]:.3f} at "
             f"{columns['clearance_at_max_speed_ratio_near_m'][chosen][k]:.3f} m")
    return (f"bound, {objective}: held in {int(held.sum())} of {held.size} scenarios{worst} "
            "(estimates in simulation, not a certified safety function)")


def lap_time_line(table, reference: str, objective: str) -> str:
    """One line: where ``objective`` completes the lap sooner than ``reference``."""
    result = comparison(table, reference, objective, "completion_time_s")
    if result["positions"] == 0:
        return f"lap time, {objective} vs {reference}: no completed laps to compare"
    return (f"lap time, {objective} vs {reference}: shorter at "
            f"{100 * result['share_lower']:.0f} % of {result['positions']} positions, median "
            f"change {result['median_gain']:+.3f} s ({100 * result['median_relative_gain']:+.1f} %)")


def _heat_maps(rows, xs, ys, zs, title: str, cmap: str, path: Path, symmetric: bool = False,
               base_frame: str = DEFAULT_BASE_FRAME):
    """``rows``: [(row label, [values at each z])]; one subplot per (row, z); the axes are in
    the robot's ``base_frame``."""
    figure, axes = plt.subplots(len(rows), len(zs), squeeze=False, layout="constrained",
                                figsize=(3.6 * len(zs) + 1.2, 3.0 * len(rows) + 0.6))
    finite = np.concatenate([v[np.isfinite(v)] for _, maps in rows for v in maps] or [np.array([])])
    if finite.size == 0:
        vmin, vmax = 0.0, 1.0
    elif symmetric:
        vmax = max(float(np.max(np.abs(finite))), 1e-12)
        vmin = -vmax
    else:
        vmin, vmax = float(finite.min()), float(finite.max())
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
    mesh = None
    for r, (label, maps) in enumerate(rows):
        for c, (z, values) in enumerate(zip(zs, maps)):
            ax = axes[r][c]
            mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(values), shading="nearest",
                                 cmap=cmap, vmin=vmin, vmax=vmax)
            ax.set_aspect("equal")
            ax.set_title(f"{label}\nz = {z:g} m", fontsize=8)
            ax.set_xlabel(f"person x [m] ({base_frame})", fontsize=8)
            ax.set_ylabel(f"person y [m] ({base_frame})", fontsize=8)
            if not np.isfinite(values).any():
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
    figure.colorbar(mesh, ax=axes, shrink=0.85, label=title)
    figure.suptitle(title)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def make_figures(table, objectives, out_dir: str | Path,
                 base_frame: str = DEFAULT_BASE_FRAME) -> list[Path]:
    """Write the maps and the difference map under ``out_dir``, their axes labelled with the
    robot's ``base_frame`` (the frame of the person's positions); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    columns = _columns(table)
    xs, ys, zs = (sorted(set(columns[axis].tolist())) for axis in ("human_x", "human_y", "human_z"))
    paths = []
    for column, title, cmap in MAPPED:
        rows = [(name, [grid_values(columns, name, column, xs, ys, z) for z in zs])
                for name in objectives]
        paths.append(_heat_maps(rows, xs, ys, zs, title, cmap, out / f"map_{column}.png",
                                base_frame=base_frame))
    reference = objectives[0]
    if len(objectives) > 1:
        base = [grid_values(columns, reference, DIFFERENCE_COLUMN, xs, ys, z) for z in zs]
        rows = [(f"{name} − {reference}",
                 [grid_values(columns, name, DIFFERENCE_COLUMN, xs, ys, z) - b
                  for z, b in zip(zs, base)]) for name in objectives[1:]]
        paths.append(_heat_maps(rows, xs, ys, zs, "Δ min v_max [m/s] (> 0: the objective helps)",
                                "RdBu", out / f"difference_{DIFFERENCE_COLUMN}.png", symmetric=True,
                                base_frame=base_frame))
    return paths
