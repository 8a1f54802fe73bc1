"""The speed governor in the loop, end to end in force units: at the governor's v_max the
simulated peak force should reach the region's F_T and not exceed it (docs/contact-validation.md).

A governed approach (``governed_approach``): the arm starts at the paper's rest posture moving
its tip along a straight path (``HeldPath``) at ``tip_speed`` [m/s] toward a person point of
one body region (a sphere of ``radius`` [m], ``distance`` [m] ahead of the tip); the posture
controller runs at 1 kHz with the governor (``speed_governor: iso_ts_15066``, safety factor 1:
the predicted approach speed may reach v_max itself), the person offered at every cycle.
    1. A pilot run without contact force finds the first cycle at which the contact monitor
       sees the person touched: the contact point (fixed in its link), u_c, v_c and the
       monitor's figures there (v_max, the ISO and the controller-aware predictions).
    2. The same run (deterministic: the same trajectory up to the touch) with the body part's
       surface through that point, normal u_c: the simulated peak force.
With the monitor's correction the governed v_c is v_max/κ and the peak is predicted at F_T;
``monitor_correction=False`` shows the ISO-only governor for comparison.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..core.offline.experiment import PAPER_Q0
from ..core.robot.model import ArmModel
from ..core.safety.body_model import load_body_model, reduced_mass
from ..core.safety.controlled_contact import HORIZON_PERIODS
from .collision import FIRST_STEP, Collision, simulate

APPROACH_WINDOW = 2.0   # s: the pilot's limit to reach the person


def governed_approach(region_name: str, direction=(0.0, -1.0, 0.0), tip_speed: float = 0.25,
                      distance: float = 0.12, radius: float = 0.08, safety_factor: float = 1.0,
                      monitor_correction: bool = True, arm: ArmModel | None = None,
                      timestep: float = FIRST_STEP) -> dict:
    """One governed approach (module docstring): a results row (dict)."""
    arm = arm or ArmModel()
    region = load_body_model().region(region_name)
    q = np.array(PAPER_Q0)
    state = arm.state(q, np.zeros(arm.n))
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    velocity = tip_speed * d
    qd = np.linalg.pinv(state.J) @ velocity
    person = state.x + d * (distance + radius)
    parameters = (("objective", "none"), ("speed_governor", "iso_ts_15066"),
                  ("safety_factor", float(safety_factor)), ("human_radius", float(radius)),
                  ("human_body_region", region_name))
    pilot = Collision(tuple(q), tuple(qd), "arm_7_link", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), region,
                      APPROACH_WINDOW, 1.0, "on", tuple(velocity), parameters,
                      touch_point=(1e3, 0.0, 0.0), human=tuple(person),
                      monitor_correction=monitor_correction)
    found = simulate(pilot, timestep, arm, stop_at_monitor_touch=True)
    step = found.touch_step
    if step is None or step.contact is None or step.contact.distance > 0.0:
        raise RuntimeError(f"the arm did not reach the person within {APPROACH_WINDOW} s")
    contact = step.contact
    link = arm.model.names[contact.joint_id].replace("_joint", "_link")
    mu = reduced_mass(contact.reflected_mass, region.mass)
    period = 2.0 * math.pi * math.sqrt(mu / region.stiffness)
    world_point = arm._R_base @ contact.contact_point + arm._p_base
    collision = replace(pilot, link=link, local_point=tuple(contact.local_point),
                        normal=tuple(arm._R_base @ contact.direction),
                        touch_point=tuple(world_point), period=period,
                        window=found.touch_time + 1.1 * HORIZON_PERIODS * period)
    result = simulate(collision, timestep, arm)
    finer = simulate(collision, 0.5 * timestep, arm)
    return {"region": region_name, "link": contact.link_name, "monitor_correction": monitor_correction,
            "safety_factor": safety_factor, "approach_speed": contact.approach_speed,
            "permissible_speed": contact.permissible_speed, "controlled_factor": contact.controlled_factor,
            "speed_scaling": step.speed_scaling, "reflected_mass": contact.reflected_mass,
            "predicted_force": contact.predicted_force,
            "predicted_force_controlled": contact.predicted_force_controlled,
            "force_limit": region.force_limit, "simulated_peak_force": finer.peak_force,
            "peak_change_on_halving": abs(finer.peak_force - result.peak_force) / finer.peak_force,
            "physics_step": 0.5 * timestep, "touch_time": found.touch_time,
            "contact_duration": finer.duration,
            "peak_over_force_limit": finer.peak_force / region.force_limit}


#: (region, tip speed [m/s]) of the governed approaches (DESIGN.md "Where the LWA4D binds"):
#: the face's v_max lies within what the tip reaches within the joint speed limits along this
#: path (0.24 m/s), the forehead's (~0.28 m/s) beyond it: there the governor's joint-speed cap
#: σ_q binds first and the peak stays below F_T (docs/contact-validation.md)
GOVERNED_CASES = (("face", 0.25), ("skull_forehead", 0.4))


def governed_rows(arm: ArmModel | None = None) -> list[dict]:
    """Rows (``campaign.COLUMNS``) of ``GOVERNED_CASES``, each with the corrected governor
    (case ``governed``) and the ISO-only one (``governed_iso_only``)."""
    from .campaign import COLUMNS
    rows = []
    for region, speed in GOVERNED_CASES:
        for correction in (True, False):
            r = governed_approach(region, tip_speed=speed, monitor_correction=correction, arm=arm)
            row = {name: math.nan for name in COLUMNS}
            row.update({key: r[key] for key in ("region", "link", "approach_speed", "reflected_mass",
                                                "predicted_force", "predicted_force_controlled",
                                                "simulated_peak_force", "force_limit",
                                                "physics_step", "contact_duration")})
            row.update(oblique_deg=0.0, controller="on", body="slide",
                       case="governed" if correction else "governed_iso_only",
                       ratio=r["simulated_peak_force"] / r["predicted_force_controlled"],
                       ratio_iso=r["simulated_peak_force"] / r["predicted_force"],
                       source=f"governed approach at {speed:g} m/s, safety factor 1",
                       status="ok", error="", halvings=1, contact_opened=True)
            rows.append(row)
    return rows


def governed_lines(rows) -> list[str]:
    """``at the governor's v_max`` lines: F_sim / F_T per governed row."""
    lines = []
    for row in rows:
        if str(row["case"]).startswith("governed") and row["status"] == "ok":
            which = "controller-aware" if row["case"] == "governed" else "ISO-only"
            lines.append(f"at the governor's v_max ({which} monitor, safety factor 1), {row['region']}: "
                         f"v_c {row['approach_speed']:.4f} m/s, simulated peak "
                         f"{row['simulated_peak_force']:.2f} N = {row['simulated_peak_force'] / row['force_limit']:.4f} F_T")
    return lines
