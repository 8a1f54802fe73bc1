"""Simulate the cases, one row each, and summarise them (``lwa4 validate-contact``).

``case_row(case)`` is a pure function of the case (a Dask task): the converged simulated peak
(``collision.converged_peak``), MuJoCo's own m_R at the first touch and the prediction of the
row, ``ratio`` = simulated / the prediction that applies (ISO/TS 15066 with the controller
off, the controller-aware one with it on) and ``ratio_motion`` = simulated / the prediction
with the arm's motion during the contact (``core.safety.contact_motion``). A case that fails becomes a row with
``status: failed`` and its error, never a crash of the campaign.

``summary_lines(rows)``: median, 95th percentile and worst ratio per group (controller,
head-on/oblique, stress case) and the targets of docs/contact-validation.md.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from ..core.robot.model import ArmModel
from .cases import Case
from .collision import converged_peak
from .mujoco_model import body_point, build_collision_model, reflected_mass

#: results.parquet columns, in order (DESIGN.md "Interface contract" names the first ones)
COLUMNS = ("region", "link", "oblique_deg", "controller", "approach_speed", "reflected_mass",
           "reflected_mass_mujoco", "predicted_force", "predicted_force_controlled",
           "simulated_peak_force", "ratio", "ratio_iso", "predicted_force_motion", "ratio_motion",
           "drift", "inverse_mass_rate", "predicted_force_frozen", "ratio_frozen",
           "first_peak_force", "case", "body", "physics_step",
           "halvings", "contact_duration", "contact_opened", "effort_ratio",
           "joint_speed_ratio", "force_limit", "source", "status", "error", "wall_s")

_ARM = None


def _arm() -> ArmModel:
    global _ARM
    if _ARM is None:
        _ARM = ArmModel()
    return _ARM


def mujoco_reflected_mass(case: Case, arm: ArmModel) -> float:
    """m_R [kg] at the case's first touch from MuJoCo's M and Jacobian."""
    c = case.collision
    model = build_collision_model(arm.urdf_path, contact_point=np.zeros(3), normal=c.normal,
                                  body_mass=1.0, timestep=1e-3, body="welded")
    data = mujoco.MjData(model)
    data.qpos[:arm.n] = c.q
    mujoco.mj_forward(model, data)
    link_id = model.body(c.link).id
    point = body_point(model, data, link_id, np.asarray(c.local_point))
    return reflected_mass(model, data, link_id, point, np.asarray(c.normal), arm.n)


def case_row(case: Case) -> dict:
    """One results row (module docstring)."""
    started = time.perf_counter()
    c = case.collision
    row = {"region": case.region, "link": case.link, "oblique_deg": case.oblique_deg,
           "controller": c.controller, "approach_speed": case.approach_speed,
           "reflected_mass": case.reflected_mass, "predicted_force": case.predicted_force,
           "predicted_force_controlled": case.predicted_force_controlled, "case": case.case,
           "predicted_force_motion": case.predicted_force_motion, "drift": case.drift,
           "inverse_mass_rate": case.inverse_mass_rate,
           "predicted_force_frozen": case.predicted_force_frozen,
           "body": c.body, "joint_speed_ratio": case.joint_speed_ratio,
           "force_limit": c.region.force_limit, "source": case.source}
    try:
        arm = _arm()
        row["reflected_mass_mujoco"] = mujoco_reflected_mass(case, arm)
        result = converged_peak(c, arm)
        prediction = case.predicted_force_controlled if c.controller == "on" else case.predicted_force
        row.update(simulated_peak_force=result.peak_force,
                   ratio=result.peak_force / prediction,
                   ratio_iso=result.peak_force / case.predicted_force,
                   ratio_motion=(result.peak_force / case.predicted_force_motion
                                 if case.predicted_force_motion > 0.0 else math.nan),
                   ratio_frozen=(result.peak_force / case.predicted_force_frozen
                                 if case.predicted_force_frozen > 0.0 else math.nan),
                   first_peak_force=result.first_peak_force,
                   physics_step=result.timestep, halvings=result.halvings,
                   contact_duration=result.duration, contact_opened=result.opened,
                   effort_ratio=result.effort_ratio, status="ok", error="")
    except Exception as exc:    # one failed case is a row, not the end of the campaign
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["wall_s"] = time.perf_counter() - started
    return {name: row.get(name, math.nan) for name in COLUMNS}


def group_name(row: dict) -> str:
    angle = "head-on" if row["oblique_deg"] == 0 else f"oblique {row['oblique_deg']:g}°"
    text = f"controller {row['controller']}, {angle}"
    return text if row["case"] == "nominal" else f"{row['case']} ({text})"


def ratio_statistics(ratios) -> dict:
    """median, 95th percentile, worst (largest |ratio − 1|), min and max of ``ratios``."""
    r = np.asarray(ratios, dtype=float)
    worst = float(r[np.argmax(np.abs(r - 1.0))])
    return {"count": int(r.size), "median": float(np.median(r)),
            "p95": float(np.percentile(r, 95)), "min": float(r.min()), "max": float(r.max()),
            "worst": worst, "p95_abs_error": float(np.percentile(np.abs(r - 1.0), 95))}


def grouped(rows, key: str = "ratio") -> dict:
    """``ratio_statistics`` of column ``key`` per group (rows where it is finite)."""
    groups = {}
    for row in rows:
        if row["status"] == "ok" and math.isfinite(row.get(key, math.nan)):
            groups.setdefault(group_name(row), []).append(row[key])
    return {name: ratio_statistics(values) for name, values in groups.items()}


def summary_lines(rows) -> list[str]:
    """``<group>: n, median, p95, worst ratio`` lines (ratio = simulated / prediction), with
    the nominal groups' figures against the prediction with the motion during the contact."""
    lines = []
    motion = grouped(rows, "ratio_motion")
    for name, s in grouped(rows).items():
        line = (f"{name}: {s['count']} collisions, F_sim/F_pred median {s['median']:.4f}, "
                f"95th percentile {s['p95']:.4f}, worst {s['worst']:.4f} "
                f"(range {s['min']:.4f}–{s['max']:.4f})")
        m = motion.get(name)
        if m is not None and name.startswith("controller"):
            line += (f"; with the motion during the contact: median {m['median']:.4f}, "
                     f"|F_sim/F_pred − 1| 95th percentile {m['p95_abs_error']:.4f}, worst {m['worst']:.4f} "
                     f"(range {m['min']:.4f}–{m['max']:.4f})")
        lines.append(line)
    failed = sum(row["status"] != "ok" for row in rows)
    if failed:
        lines.append(f"{failed} collision(s) failed (see the error column)")
    return lines


def run_cases(cases, client=None, progress=None) -> list[dict]:
    """Rows of ``cases`` in order: on the Dask ``client`` when given, else here;
    ``progress(failed: bool)`` after each row."""
    if client is None:
        rows = []
        for case in cases:
            rows.append(case_row(case))
            if progress is not None:
                progress(rows[-1]["status"] != "ok")
        return rows
    from distributed import as_completed
    futures = client.map(case_row, cases, pure=False)
    index = {future.key: i for i, future in enumerate(futures)}
    rows = [None] * len(cases)
    for future in as_completed(futures):
        row = future.result()
        rows[index[future.key]] = row
        future.release()
        if progress is not None:
            progress(row["status"] != "ok")
    return rows


def write_parquet(rows, path) -> None:
    """``results.parquet``: one row per collision, ``COLUMNS`` in order."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.table({name: [row[name] for row in rows] for name in COLUMNS})
    pq.write_table(table, str(path))
