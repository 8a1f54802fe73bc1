"""Metrics of a recorded run, recomputed from its joint states with the arm model.

Time base: the header stamps of /joint_states (simulated time from sim_arm). Every other
stamped topic is matched to a joint state by its exact stamp (the controller stamps its
diagnostics with the stamp of the state it answers); /human/position is held (zero-order).
Stamps below 10⁶ s are taken as simulated time from the start of the simulation; larger
(epoch) stamps are made relative to the first joint state.

Recomputed from q, q̇ (``core.robot.model.ArmModel``): tip position x(q), uᵀJJᵀu with the recorded u
(the diagnostics' ``force_direction_x/y/z``, else ``/posture_controller/force_direction`` in
older bags; the packaged default direction if absent), φ, the effective mass along u. The
desired tip position is the recorded one (``tip_desired_x/y/z``, else
``/posture_controller/tip_position_desired``); if absent, it is rebuilt from the packaged
controller config, started at the tip position of the first joint state (``desired_source``
says which). ‖ė_N‖, the objective value, σ_min and saturation come from the diagnostics topic.
``core.offline.metrics.tracking_metrics`` then gives the same keys as ``lwa4 experiment``. When the
diagnostics carry the controller's appended ``null_space_scale`` and ``task_exceeds_speed_limit``
(bags of older controllers do not), ``speed_scaled_samples`` and
``task_over_speed_limit_samples`` are reported too, as ``core.offline.experiment.log_metrics`` does;
otherwise those keys are absent.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.offline.metrics import TRANSIENT_S, compare_force_runs, tracking_metrics
from ..interface import (COMMANDS_TOPIC, DIAGNOSTICS_TOPIC, FORCE_DIRECTION_TOPIC,
                         HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC, TIP_POSITION_DESIRED_TOPIC,
                         TIP_POSITION_TOPIC)
from .bag import RunData, Series

SIM_TIME_LIMIT_S = 1e6
AGREEMENT_REL_TOL = 1e-6


def time_origin_ns(run: RunData) -> int:
    """0 for simulated-time stamps, else the first joint-state stamp (see module doc)."""
    if len(run.q) == 0:
        return 0
    first = int(run.q.stamp_ns[0])
    return 0 if first < SIM_TIME_LIMIT_S * 1e9 else first


CLOCK_MARGIN_NS = 1_000_000_000


def person_on_state_clock(person_stamps: np.ndarray, state_stamps: np.ndarray) -> bool:
    """Whether the human stamps use the joint states' clock: most of them (≥ half) lie within
    the joint-state stamp range widened by ``CLOCK_MARGIN_NS`` (a person published from before
    the first or after the last state still counts). Wall-clock stamps (~1.7e18 ns) against
    simulated time from 0 are never within it."""
    if not person_stamps.size or not state_stamps.size:
        return False
    lo, hi = state_stamps.min() - CLOCK_MARGIN_NS, state_stamps.max() + CLOCK_MARGIN_NS
    inside = np.count_nonzero((person_stamps >= lo) & (person_stamps <= hi))
    return 2 * inside >= person_stamps.size


def align(series: Series, stamps: np.ndarray) -> np.ndarray:
    """Values of ``series`` at exactly ``stamps`` (N, k); NaN rows where it has no sample."""
    width = series.values.shape[1] if series.values.ndim == 2 else 0
    out = np.full((stamps.size, width), np.nan)
    if len(series) == 0:
        return out
    idx = np.searchsorted(series.stamp_ns, stamps)
    idx_c = np.clip(idx, 0, len(series) - 1)
    hit = series.stamp_ns[idx_c] == stamps
    out[hit] = series.values[idx_c[hit]]
    return out


def hold(series: Series, stamps: np.ndarray) -> np.ndarray:
    """Last value of ``series`` at or before each stamp (zero-order hold); NaN before the first."""
    width = series.values.shape[1]
    out = np.full((stamps.size, width), np.nan)
    if len(series) == 0:
        return out
    idx = np.searchsorted(series.stamp_ns, stamps, side="right") - 1
    ok = idx >= 0
    out[ok] = series.values[idx[ok]]
    return out


def fill_hold(values: np.ndarray, fallback) -> np.ndarray:
    """Replace NaN rows by the previous finite row (the first ones by ``fallback``)."""
    out = values.copy()
    last = np.asarray(fallback, dtype=float)
    for k in range(out.shape[0]):
        if np.isfinite(out[k]).all():
            last = out[k]
        else:
            out[k] = last
    return out


class Recomputed:
    """Per-sample arrays of a run on the joint-state time base (see module doc)."""

    def __init__(self, run: RunData, model, controller_config=None):
        from ..core.control.config import ControllerConfig
        config = controller_config or ControllerConfig.from_parameters({})
        self.run = run
        stamps = run.q.stamp_ns
        self.stamps = stamps
        self.t = (stamps - time_origin_ns(run)) / 1e9
        self.q, self.qd = run.q.values, run.qd.values
        n = len(stamps)
        self.notes = []
        # Force direction u: recorded (held over missing stamps) or the configured default.
        if len(run.force_direction):
            u = hold(run.force_direction, stamps)
            self.u = fill_hold(u, run.force_direction.values[0])
            self.u_source = run.vector_sources.get(FORCE_DIRECTION_TOPIC, FORCE_DIRECTION_TOPIC)
        else:
            self.u = np.tile(np.asarray(config.default_direction, dtype=float), (n, 1))
            self.u_source = "default_direction of the packaged config (topic absent)"
        norms = np.linalg.norm(self.u, axis=1, keepdims=True)
        self.u = self.u / np.where(norms > 0, norms, 1.0)
        x = np.empty((n, 3))
        force = np.empty(n)
        mass = np.empty(n)
        qd = np.nan_to_num(self.qd)
        for k in range(n):
            state = model.state(self.q[k], qd[k])
            x[k] = state.x
            w = state.J.T @ self.u[k]
            force[k] = w @ w
            h = w @ state.M_inv @ w
            mass[k] = 1.0 / h if h > 0 else math.inf
        self.x, self.force_measure, self.effective_mass = x, force, mass
        self.phi = 1.0 / np.sqrt(np.where(force > 0, force, np.nan))
        # Desired tip position: recorded, else rebuilt from the packaged config.
        if len(run.tip_desired):
            self.x_desired = align(run.tip_desired, stamps)
            self.desired_source = run.vector_sources.get(TIP_POSITION_DESIRED_TOPIC,
                                                         TIP_POSITION_DESIRED_TOPIC)
        elif n:
            trajectory = config.make_trajectory(model.tip_position(self.q[0]))
            t_rel = self.t - self.t[0]
            self.x_desired = np.array([trajectory.sample(float(tk))[0] for tk in t_rel])
            self.desired_source = ("rebuilt from the packaged controller config, started at the "
                                   "first joint state (topic absent)")
        else:
            self.x_desired = np.empty((0, 3))
            self.desired_source = "none"
        self.tip_error = np.linalg.norm(self.x_desired - self.x, axis=1)
        self.diag = {name: align(Series(run.diagnostics.stamp_ns, run.diagnostics.values[:, [i]]),
                                 stamps)[:, 0]
                     for i, name in enumerate(run.diagnostic_names)} if len(run.diagnostics) else {}
        self.human_matched_by = None
        self.human = self._human(run, stamps)

    def _human(self, run: RunData, stamps):
        """The human position held on the joint-state samples: by header stamp when both use
        the same clock (``person_on_state_clock``: human_publisher with use_sim_time, as
        ``lwa4 demo`` starts it), else (wall-clock stamps against simulated time) by bag time."""
        if not len(run.human) or not len(stamps):
            return None
        if person_on_state_clock(run.human.stamp_ns, stamps):
            self.human_matched_by = "header stamp"
            return hold(run.human, stamps)
        if run.human.log_ns is None or run.q.log_ns is None:
            return None
        self.human_matched_by = "bag time"
        self.notes.append("/human/position stamps are on another clock than /joint_states: "
                          "matched by bag (receive) time")
        order = np.argsort(run.human.log_ns, kind="stable")
        by_log = Series(run.human.log_ns[order], run.human.values[order])
        return hold(by_log, run.q.log_ns)

    def diagnostic(self, name: str) -> np.ndarray:
        """Diagnostics value ``name`` per sample (NaN where not recorded)."""
        values = self.diag.get(name)
        return values if values is not None else np.full(self.t.size, np.nan)


def _first_last_finite(values):
    finite = np.flatnonzero(np.isfinite(values))
    if not finite.size:
        return float("nan"), float("nan")
    return float(values[finite[0]]), float(values[finite[-1]])


def _nanmax(values):
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else float("nan")


def configuration_changes(t, qd, limits_velocity, window_s: float = 1.0, after: float = TRANSIENT_S,
                          max_peaks: int = 5) -> list:
    """Peaks of the joint speed (a posture change: paper Fig. 3a/4a, "after second 14").

    A peak is a sample where S = max_j |q̇_j|/q̇_max,j is the largest within ±``window_s``,
    after ``after`` s, and above both 0.25 and twice the median of S over the run. Returns up to
    ``max_peaks`` highest peaks in time order: time [s], S, ‖q̇‖ and the three fastest joints.
    """
    if len(t) < 3:
        return []
    fraction = np.abs(np.nan_to_num(qd)) / limits_velocity
    s = fraction.max(axis=1)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    half = max(1, int(round(window_s / dt))) if dt > 0 else 1
    threshold = max(0.25, 2.0 * float(np.median(s)))
    # Running maximum over ±half samples (a strided max over a padded array).
    padded = np.pad(s, half, mode="constant", constant_values=-np.inf)
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    local_max = windows.max(axis=1)
    candidates = np.flatnonzero((s == local_max) & (s > threshold) & (t >= after))
    # Plateaus: keep the first sample of equal neighbours.
    keep = [i for j, i in enumerate(candidates) if j == 0 or i - candidates[j - 1] > half]
    keep = sorted(sorted(keep, key=lambda i: -s[i])[:max_peaks])
    peaks = []
    for i in keep:
        order = np.argsort(-fraction[i])[:3]
        peaks.append({"t_s": float(t[i]), "speed_fraction": float(s[i]),
                      "speed_norm_rad_s": float(np.linalg.norm(np.nan_to_num(qd[i]))),
                      "fastest_joints": [int(j) + 1 for j in order]})
    return peaks


def topic_statistics(run: RunData) -> dict:
    """Per topic: count, mean rate and largest gap over bag (receive) time; for stamped topics
    also over header stamps, with duplicated and backward stamps counted."""
    stamped = {JOINT_STATES_TOPIC: run.q.stamp_ns, DIAGNOSTICS_TOPIC: run.diagnostics.stamp_ns,
               TIP_POSITION_TOPIC: run.tip.stamp_ns,
               TIP_POSITION_DESIRED_TOPIC: run.tip_desired.stamp_ns,
               FORCE_DIRECTION_TOPIC: run.force_direction.stamp_ns,
               HUMAN_POSITION_TOPIC: run.human.stamp_ns}
    raw_stamps = {}
    for topic in stamped:
        msgs = run.contents.messages(topic)
        if msgs:
            raw_stamps[topic] = np.fromiter((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                                             for m in msgs), dtype=np.int64, count=len(msgs))
    stats = {}
    for topic, record in sorted(run.contents.topics.items()):
        ns = np.sort(np.asarray(record.log_times, dtype=np.int64))
        times = (ns - ns[0]) / 1e9 if ns.size else ns / 1e9   # offsets first: ns precision
        entry = {"type": record.msgtype, "count": record.count}
        if times.size >= 2:
            span = times[-1] - times[0]
            gaps = np.diff(times)
            entry.update(rate_hz=float((times.size - 1) / span) if span > 0 else float("inf"),
                         max_gap_s=float(gaps.max()), median_gap_s=float(np.median(gaps)))
        if topic in raw_stamps and raw_stamps[topic].size >= 2:
            s = raw_stamps[topic]
            diffs = np.diff(s)
            sorted_gaps = np.diff(np.sort(s)) / 1e9
            span = (s.max() - s.min()) / 1e9
            entry.update(stamp_rate_hz=float((s.size - 1) / span) if span > 0 else float("inf"),
                         max_stamp_gap_s=float(sorted_gaps.max()),
                         duplicate_stamps=int(np.count_nonzero(diffs == 0)),
                         backward_stamps=int(np.count_nonzero(diffs < 0)))
        stats[topic] = entry
    return stats


def command_statistics(run: RunData, n: int) -> dict:
    """Commands: how many, how many invalid (length ≠ n or non-finite), labelled with a state
    stamp, answering a recorded joint state; warnings logged by sim_arm on /rosout."""
    stamps = set(run.q.stamp_ns.tolist())
    invalid = sum(1 for _, _, data in run.commands
                  if len(data) != n or not all(math.isfinite(v) for v in data))
    labelled = [s for s, _, _ in run.commands if s is not None]
    sim_warnings = [text for _, name, level, text in run.rosout if "sim_arm" in name and level >= 30]
    return {
        "count": len(run.commands),
        "invalid": invalid,
        "labelled": len(labelled),
        "answering_recorded_state": sum(1 for s in labelled if s in stamps),
        "sim_arm_warnings_on_rosout": len(sim_warnings),
        "sim_arm_rejections_on_rosout": sum(1 for text in sim_warnings if "reject" in text.lower()),
    }


def _agreement(recomputed, recorded) -> dict | None:
    recomputed, recorded = np.asarray(recomputed, float), np.asarray(recorded, float)
    mask = np.isfinite(recorded).reshape(recorded.shape[0], -1).all(axis=1) & \
        np.isfinite(recomputed).reshape(recomputed.shape[0], -1).all(axis=1)
    if not mask.any():
        return None
    diff = np.abs(recomputed[mask] - recorded[mask])
    scale = np.maximum(np.abs(recorded[mask]), 1e-12)
    rel = float((diff / scale).max())
    return {"samples": int(mask.sum()), "max_abs_diff": float(diff.max()), "max_rel_diff": rel,
            "agree": bool(rel <= AGREEMENT_REL_TOL or float(diff.max()) <= 1e-9)}


def run_metrics(run: RunData, model, controller_config=None) -> tuple[dict, Recomputed]:
    """Metrics of one recorded run (``tracking_metrics`` keys + bag-specific ones) and the
    recomputed arrays (for the figures). Missing topics give NaN values and a warning."""
    warnings = list(run.warnings)
    if len(run.q) < 2:
        what = ("absent" if JOINT_STATES_TOPIC not in run.contents.topics
                else f"has only {len(run.q)} usable messages")
        warnings.append(f"/joint_states {what}: no metrics recomputed")
        return {"warnings": warnings, "topics": topic_statistics(run)}, None
    rec = Recomputed(run, model, controller_config)
    mask = np.isfinite(rec.x_desired).all(axis=1)
    if not mask.any():
        warnings.append("no joint state has a desired tip position: no tracking metrics")
        mask = np.ones(rec.t.size, dtype=bool)
    e_N = rec.diagnostic("subtask_error_norm")
    objective = rec.diagnostic("objective")
    if not len(run.diagnostics):
        warnings.append("/posture_controller/diagnostics absent: ‖ė_N‖, objective, σ_min and "
                        "saturation not available (objective shown as the recomputed uᵀJJᵀu)")
        objective = rec.force_measure.copy()
    t = rec.t[mask]
    metrics = tracking_metrics(t, rec.q[mask], np.nan_to_num(rec.qd[mask]), rec.x[mask],
                               rec.x_desired[mask], e_N[mask], objective[mask],
                               rec.force_measure[mask], model.limits)
    after = t >= TRANSIENT_S
    metrics["max_subtask_error_after_2s"] = _nanmax(e_N[mask][after]) if after.any() else float("nan")
    metrics["objective_start"], metrics["objective_end"] = _first_last_finite(objective[mask])
    metrics["effective_mass_start_kg"] = float(rec.effective_mass[mask][0])
    metrics["effective_mass_end_kg"] = float(rec.effective_mass[mask][-1])
    sigma = rec.diagnostic("sigma_min")[mask]
    metrics["min_sigma_min_m"] = float(np.nanmin(sigma)) if np.isfinite(sigma).any() else float("nan")
    saturated = rec.diagnostic("saturated_joints")[mask]
    metrics["saturated_samples"] = int(np.count_nonzero(np.nan_to_num(saturated) > 0))
    # Beyond the contract's diagnostics names: used when a controller publishes them.
    if "null_space_scale" in rec.diag:
        metrics["speed_scaled_samples"] = int(np.count_nonzero(rec.diag["null_space_scale"][mask] < 1.0))
    if "task_exceeds_speed_limit" in rec.diag:
        metrics["task_over_speed_limit_samples"] = int(np.count_nonzero(
            np.nan_to_num(rec.diag["task_exceeds_speed_limit"][mask]) > 0))
    margin = np.minimum(rec.q - model.limits.lower, model.limits.upper - rec.q)
    metrics["min_position_limit_margin_per_joint_rad"] = margin.min(axis=0).tolist()
    metrics["configuration_changes"] = configuration_changes(rec.t, rec.qd, model.limits.velocity)
    metrics["desired_source"] = rec.desired_source
    metrics["u_source"] = rec.u_source
    metrics["human_matched_by"] = rec.human_matched_by
    metrics["t_start_s"], metrics["t_end_s"] = float(rec.t[0]), float(rec.t[-1])
    metrics["agreement_with_diagnostics"] = {
        key: value for key, value in {
            "tip_position": _agreement(rec.x, align(run.tip, rec.stamps)) if len(run.tip) else None,
            "tip_error_norm": _agreement(rec.tip_error, rec.diagnostic("tip_error_norm")),
            "force_measure": _agreement(rec.force_measure, rec.diagnostic("force_measure")),
            "force_transmission_ratio": _agreement(rec.phi, rec.diagnostic("force_transmission_ratio")),
            "effective_mass": _agreement(rec.effective_mass, rec.diagnostic("effective_mass")),
        }.items() if value is not None}
    for key, value in metrics["agreement_with_diagnostics"].items():
        if not value["agree"]:
            warnings.append(f"recomputed {key} disagrees with the diagnostics topic: max "
                            f"|Δ| {value['max_abs_diff']:.3g} (relative {value['max_rel_diff']:.3g}) "
                            f"over {value['samples']} samples")
    metrics["commands"] = command_statistics(run, model.n)
    metrics["topics"] = topic_statistics(run)
    for topic in (JOINT_STATES_TOPIC, DIAGNOSTICS_TOPIC,
                  TIP_POSITION_DESIRED_TOPIC, FORCE_DIRECTION_TOPIC,
                  COMMANDS_TOPIC):
        if topic not in run.contents.topics:
            warnings.append(f"{topic} not in the bag")
    metrics["notes"] = rec.notes
    metrics["warnings"] = warnings
    return metrics, rec


def compare_runs(name_a: str, rec_a: Recomputed, name_b: str, rec_b: Recomputed,
                 after: float = 5.0) -> dict:
    """Which run kept uᵀJJᵀu higher, by how much and over which intervals (common time span,
    run b interpolated onto run a's samples); plus ``compare_force_runs`` when a is the
    minimisation run."""
    t = rec_a.t
    lo, hi = max(t[0], rec_b.t[0]), min(t[-1], rec_b.t[-1])
    mask = (t >= lo) & (t <= hi)
    if mask.sum() < 2:
        return {"runs": [name_a, name_b], "error": "no common time span"}
    t = t[mask]
    fa = rec_a.force_measure[mask]
    fb = np.interp(t, rec_b.t, rec_b.force_measure)
    higher = fa > fb
    intervals, start = [], None
    for k, flag in enumerate(higher):
        if flag and start is None:
            start = k
        if start is not None and (not flag or k == len(higher) - 1):
            end = k if flag else k - 1
            if t[end] - t[start] >= 0.05:
                intervals.append([float(t[start]), float(t[end])])
            start = None
    late = t >= after
    result = {
        "runs": [name_a, name_b],
        "common_span_s": [float(lo), float(hi)],
        "fraction_of_time_a_higher": float(higher.mean()),
        "a_higher_intervals_s": intervals,
        "mean_ratio_a_over_b": float(np.mean(fa / fb)),
        "mean_ratio_after_s": after,
        "mean_ratio_a_over_b_after": float(np.mean(fa[late] / fb[late])) if late.any() else float("nan"),
        "end_ratio_a_over_b": float(fa[-1] / fb[-1]),
        "higher_at_end": name_a if fa[-1] > fb[-1] else name_b,
    }
    result["force_runs"] = compare_force_runs(t, fa, t, fb, after=after)
    return result
