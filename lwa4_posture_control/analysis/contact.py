"""Contact safety of a recorded run, RECOMPUTED from its joint states and person input.

For every joint state (q, q̇) of the bag, the person input that the controller had at that
state is rebuilt from the recorded /human/position and /human/body_points with the core's
rules (``core.safety.person.PersonInput``: regions and radii from the controller config, staleness
after ``human_timeout``, both inputs together when both are fresh), and the closest pair and
its ISO/TS 15066 figures are evaluated with the core's ``ContactMonitor`` (docs/contact-safety.md). Nothing is copied from /posture_controller/contact: that topic is only compared
with the recomputation (``agreement_with_contact_topic``).

Timing: a person message is offered at the first joint state at or after it, with that
state's time (as the node does: it uses a person input with the time of the state it
answers). Messages are matched by header stamp when the person uses the joint states' clock
(``metrics.person_on_state_clock``: human_publisher with use_sim_time, as ``lwa4 demo`` starts
it), else by bag (receive) time. Over DDS the controller may receive a person message a few
states later than its stamp says (a lockstep demo: 1–12 states), so samples right after a
person update can differ from the topic: ``fraction_agreeing`` counts all samples, and
``settled`` the samples more than ``PERSON_SETTLE_S`` after every person message, where the
controller must have had the same input; ``agree`` is judged on those.

Per run (``contact_metrics``): minimum distance [m] (its time, body region, link), minimum
v_max [m/s], the ISO maxima within the controller's ``pfl_distance`` with the clearance at each
(``core.offline.metrics.contact_maxima``: v_c/v_max, F [N], F_clamp [N]) beside the
all-samples ones, time with ratio > 1 [s], penetrating samples and samples with a person. Nothing here is a certified safety function: these are estimates from
a simulation with estimated inertias.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.offline.metrics import contact_maxima
from ..core.safety.contact_motion import commanded_acceleration
from ..interface import CONTACT_NAMES, CONTACT_TOPIC
from ..metrics_table import format_contact_maxima
from .bag import RunData
from .metrics import align, person_on_state_clock

AGREEMENT_REL_TOL = 1e-6
AGREEMENT_ABS_TOL = 1e-9
PERSON_SETTLE_S = 0.02       # s after a person message in which the controller may lag (< 1/30 s)
#: the recomputed quantities compared with the contact topic (names of layout.CONTACT_NAMES)
COMPARED = ("distance", "reflected_mass", "approach_speed", "permissible_speed", "speed_ratio",
            "clamping_force")
_COLUMN = {name: i for i, name in enumerate(CONTACT_NAMES)}


class ContactRecomputed:
    """Per-sample contact values on the joint-state time base of ``rec`` (a
    ``metrics.Recomputed``): ``values`` (N × len(CONTACT_NAMES), NaN rows where no person was
    known), ``region`` / ``link`` names per sample ("" where none), ``status`` per sample
    (``core.safety.person`` NO_PERSON / PERSON_FRESH / PERSON_STALE)."""

    def __init__(self, run: RunData, rec, model, config, body_model=None):
        from ..core.safety.body_model import load_body_model
        from ..core.safety.contact import ContactMonitor
        from ..core.safety.controlled_contact import ControlledPrediction
        from ..core.safety.person import PersonInput
        self.run, self.rec = run, rec
        self.t = rec.t
        self.pfl_distance = float(config.pfl_distance)
        self.body_model = body_model or load_body_model(config.body_model_file or None)
        # as the node's session: the controller's gains, within pfl_distance
        monitor = ContactMonitor(model, self.body_model,
                                 ControlledPrediction.of(config.gains, config.pfl_distance))
        self.link_names = monitor.link_names
        person = PersonInput(config.human_timeout, config.human_body_region, config.human_radius,
                             config.body_point_regions, config.body_point_radii)
        n = rec.t.size
        self.values = np.full((n, len(CONTACT_NAMES)), np.nan)
        self.region = [""] * n
        self.link = [""] * n
        self.status = [""] * n
        self.rejected = 0
        self.matched_by = None
        events = self._events(run, rec, model.base_frame)
        keys = run.q.log_ns if self.by_log else rec.stamps     # a state's key, as the events'
        #: samples within PERSON_SETTLE_S after a person message (the controller may lag)
        event_keys = np.array([e[0] for e in events], dtype=np.int64)
        since = np.searchsorted(event_keys, keys, side="right") - 1
        self.settling = (since >= 0) & (
            keys - event_keys[np.maximum(since, 0)] < int(PERSON_SETTLE_S * 1e9))
        times = rec.stamps / 1e9
        qd = np.nan_to_num(rec.qd)
        x_desired = rec.x_desired if rec.x_desired.shape == (n, 3) else np.full((n, 3), np.nan)
        e = 0
        for k in range(n):
            while e < len(events) and events[e][0] <= keys[k]:
                _, kind, payload = events[e]
                offer = person.offer_point if kind == "point" else person.offer_body_points
                if not offer(payload, float(times[k])).accepted:
                    self.rejected += 1
                e += 1
            points, self.status[k] = person.current(float(times[k]))
            if points is None:
                continue
            # the session's ẍ_d from the last three x_d (NaN where one is missing: 0)
            monitor.command(commanded_acceleration(x_desired[k - 2:k + 1], times[k - 2:k + 1])
                            if k >= 2 else np.zeros(3))
            contact = monitor.evaluate(model.state(rec.q[k], qd[k]), points)
            self.values[k] = contact.values
            self.region[k], self.link[k] = contact.region, contact.link_name
        self.penetrations = monitor.penetrations

    def _events(self, run: RunData, rec, frame: str = "arm_base_link") -> list:
        """(key ns, kind, payload) of every person message, sorted: the key is its header
        stamp, or its bag time when the person is on another clock (module docstring)."""
        none = np.empty(0, dtype=np.int64)
        all_stamps = np.concatenate([run.human.stamp_ns if len(run.human) else none,
                                     none if run.body_points is None else run.body_points.stamp_ns])
        self.by_log = bool(all_stamps.size) and not person_on_state_clock(all_stamps, rec.stamps)
        self.matched_by = None if not all_stamps.size else ("bag time" if self.by_log
                                                            else "header stamp")
        events = []
        if len(run.human):
            keys = run.human.log_ns if self.by_log else run.human.stamp_ns
            events += [(int(key), "point", run.human.values[i]) for i, key in enumerate(keys)]
        if run.body_points is not None:
            sets = run.body_points
            keys = sets.log_ns if self.by_log else sets.stamp_ns
            events += [(int(key), "body_points", sets.points[i]) for i, key in enumerate(keys)
                       if sets.frames[i] == frame]   # the controller's rule: its base frame only
        events.sort(key=lambda item: item[0])
        return events

    def column(self, name: str) -> np.ndarray:
        return self.values[:, _COLUMN[name]]


def agreement(recomputed, recorded, settling=None) -> dict | None:
    """How well two per-sample arrays agree where both exist: samples compared, max |Δ|,
    max relative |Δ|, the fraction of samples within AGREEMENT_REL_TOL (relative) or
    AGREEMENT_ABS_TOL (absolute); with ``settling`` (a mask of samples right after a person
    update) the same over the other samples (``settled_samples``, ``settled_fraction_agreeing``,
    ``settled_max_abs_diff``); ``agree``: all (settled) samples agree. Equal infinities agree."""
    a, b = np.asarray(recomputed, float), np.asarray(recorded, float)
    mask = ~np.isnan(a) & ~np.isnan(b)
    if not mask.any():
        return None
    a, b = a[mask], b[mask]
    with np.errstate(invalid="ignore"):
        diff = np.where(a == b, 0.0, np.abs(a - b))
    diff = np.nan_to_num(diff, nan=math.inf)
    rel = diff / np.maximum(np.abs(np.where(np.isfinite(b), b, 1.0)), 1e-12)
    within = (rel <= AGREEMENT_REL_TOL) | (diff <= AGREEMENT_ABS_TOL)
    result = {"samples": int(mask.sum()), "max_abs_diff": float(diff.max()),
              "max_rel_diff": float(rel.max()), "fraction_agreeing": float(within.mean()),
              "agree": bool(within.all())}
    if settling is not None:
        settled = ~np.asarray(settling, dtype=bool)[mask]
        result["settled_samples"] = int(settled.sum())
        if settled.any():
            result["settled_fraction_agreeing"] = float(within[settled].mean())
            result["settled_max_abs_diff"] = float(diff[settled].max())
            result["agree"] = bool(within[settled].all())
    return result


def _time_over(t: np.ndarray, flag: np.ndarray) -> float:
    """Seconds during which ``flag`` holds (each sample counts until the next one)."""
    if t.size < 2:
        return 0.0
    dt = np.diff(t, append=t[-1] + np.median(np.diff(t)))
    return float(dt[flag].sum())


def contact_metrics(crec: ContactRecomputed) -> dict:
    """Per-run contact figures (module docstring) and the agreement with the contact topic."""
    known = ~np.isnan(crec.column("distance"))
    result = {"samples_with_person": int(known.sum()),
              "person_rejected_messages": int(crec.rejected),
              "person_matched_by": crec.matched_by,
              "penetrating_samples": int(crec.penetrations)}
    if not known.any():
        return result
    distance = crec.column("distance")
    k = int(np.nanargmin(distance))
    ratio = crec.column("speed_ratio")
    v_max = crec.column("permissible_speed")
    j = int(np.nanargmin(v_max))
    result.update({
        "min_distance_m": float(distance[k]),
        "min_distance_t_s": float(crec.t[k]),
        "closest_region": crec.region[k],
        "closest_link": crec.link[k],
        "reflected_mass_at_closest_kg": float(crec.column("reflected_mass")[k]),
        "min_permissible_speed_m_s": float(v_max[j]),
        "min_permissible_speed_region": crec.region[j],
        "max_speed_ratio": float(np.nanmax(ratio)),
        "time_speed_ratio_above_1_s": _time_over(crec.t, np.nan_to_num(ratio) > 1.0),
        "max_predicted_force_n": float(np.nanmax(crec.column("predicted_force"))),
        "clamping_force_at_min_distance_N": float(crec.column("clamping_force")[k]),
        "clamping_force_limit_N": float(np.nanmax(crec.column("clamping_force_limit"))),
        "force_limit_N": float(np.nanmax(crec.column("force_limit"))),
        **contact_maxima(distance, crec.pfl_distance, {
            "speed_ratio": (ratio, ""), "predicted_force": (crec.column("predicted_force"), "_N"),
            "clamping_force": (crec.column("clamping_force"), "_N")}),
    })
    topic = crec.run.contact
    if topic is not None and len(topic):
        names = list(crec.run.contact_names)
        recorded = align(topic, crec.rec.stamps)
        result["agreement_with_contact_topic"] = {
            name: value for name, value in (
                (name, agreement(crec.column(name), recorded[:, names.index(name)],
                                 crec.settling))
                for name in COMPARED if name in names) if value is not None}
    return result


def compare_permissible_speed(name_a: str, a: ContactRecomputed, name_b: str,
                              b: ContactRecomputed) -> dict:
    """The paper's claim in the field's units: over the common time span (run b interpolated
    onto a's samples, where both know the person), how often and by how much run a permits a
    higher approach speed v_max than run b."""
    ta, tb = a.t, b.t
    va, vb = a.column("permissible_speed"), b.column("permissible_speed")
    ok_b = ~np.isnan(vb)
    if ok_b.sum() < 2:
        return {"runs": [name_a, name_b], "error": "no permissible speed in run " + name_b}
    lo, hi = max(ta[0], tb[ok_b][0]), min(ta[-1], tb[ok_b][-1])
    mask = (ta >= lo) & (ta <= hi) & ~np.isnan(va)
    if mask.sum() < 2:
        return {"runs": [name_a, name_b], "error": "no common time span with a person"}
    fa = va[mask]
    fb = np.interp(ta[mask], tb[ok_b], vb[ok_b])
    ratio = fa / fb
    return {"runs": [name_a, name_b], "common_span_s": [float(lo), float(hi)],
            "fraction_of_time_a_permits_more": float(np.mean(fa > fb)),
            "mean_ratio_a_over_b": float(np.mean(ratio)),
            "min_permissible_speed_a_m_s": float(fa.min()),
            "min_permissible_speed_b_m_s": float(fb.min())}


def analyse_contact(run: RunData, rec, model, config=None):
    """(metrics, ContactRecomputed) of a run with person input, (None, None) without any;
    a run the contact monitor cannot evaluate gives ({"error": reason}, None)."""
    if rec is None or (not len(run.human) and run.body_points is None):
        return None, None
    from ..core.control.config import ControllerConfig
    from ..errors import Lwa4Error
    try:
        crec = ContactRecomputed(run, rec, model, config or ControllerConfig.from_parameters({}))
    except Lwa4Error as exc:
        return {"error": " ".join(str(exc).split())}, None
    metrics = contact_metrics(crec)
    return metrics, crec


def contact_warnings(metrics: dict) -> list[str]:
    """One warning line when quantities disagree with the contact topic away from person
    updates (``agree`` false: the worst fraction and each one's max |Δ|), one for an error."""
    if "error" in metrics:
        return [f"contact not recomputed: {metrics['error']}"]
    differ = {name: v for name, v in (metrics.get("agreement_with_contact_topic") or {}).items()
              if not v["agree"]}
    if not differ:
        return []
    worst = max(differ.values(), key=lambda v: 1 - v.get("settled_fraction_agreeing",
                                                         v["fraction_agreeing"]))
    share = 1 - worst.get("settled_fraction_agreeing", worst["fraction_agreeing"])
    return [f"recomputed contact differs from {CONTACT_TOPIC} in up to {100 * share:.2f} % of "
            f"{worst.get('settled_samples', worst['samples'])} samples more than "
            f"{PERSON_SETTLE_S:g} s after a person update (max |Δ| " + ", ".join(
                f"{name} {v.get('settled_max_abs_diff', v['max_abs_diff']):.3g}"
                for name, v in differ.items())
            + "); a loaded machine can delay person messages longer"]


def describe_contact(m: dict) -> list[str]:
    """Lines for the analysis printout."""
    if "min_distance_m" not in m:
        return [f"  contact: {m.get('error', 'no person known at any joint state')}"]
    lines = [f"  contact (recomputed, person matched by {m['person_matched_by']}): min distance "
             f"{m['min_distance_m']:.3f} m at t={m['min_distance_t_s']:.2f} s ({m['closest_region']}"
             f", {m['closest_link']}, m_R {m['reflected_mass_at_closest_kg']:.2f} kg); min v_max "
             f"{m['min_permissible_speed_m_s']:.3f} m/s ({m['min_permissible_speed_region']}); max "
             f"v_c/v_max {m['max_speed_ratio']:.3f}, {m['time_speed_ratio_above_1_s']:.3f} s above "
             f"1; {m['penetrating_samples']} penetrating samples",
             f"  {format_contact_maxima(m)}"]
    agreement = m.get("agreement_with_contact_topic") or {}
    if agreement:
        lines.append("  recomputed vs contact topic (all samples / > "
                     f"{PERSON_SETTLE_S:g} s after a person update): " + ", ".join(
                         f"{k} {100 * v['fraction_agreeing']:.1f} % / "
                         f"{100 * v.get('settled_fraction_agreeing', math.nan):.1f} % agree"
                         for k, v in agreement.items()))
    return lines


def describe_speed_comparison(c: dict) -> str:
    if "error" in c:
        return f"permissible speed {c['runs'][0]} vs {c['runs'][1]}: {c['error']}"
    a, b = c["runs"]
    return (f"permissible speed v_max {a} vs {b}: {a} permits more "
            f"{100 * c['fraction_of_time_a_permits_more']:.0f}% of the time, mean ratio "
            f"{c['mean_ratio_a_over_b']:.3f}; min v_max {c['min_permissible_speed_a_m_s']:.3f} vs "
            f"{c['min_permissible_speed_b_m_s']:.3f} m/s")
