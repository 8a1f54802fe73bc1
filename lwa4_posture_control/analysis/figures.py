"""Figures of recorded runs (matplotlib, Agg backend; PNG and an animated GIF).

- ``trajectory_figure``: the desired task trajectory in 3-D, its position and velocity over
  time (paper Fig. 2), with the recorded tip path.
- ``error_objective_figure``: tip position error, uᵀJJᵀu and ‖ė_N‖ over time, the given runs
  overlaid (paper Fig. 3: minimisation vs maximisation).
- ``joints_figure``: joint positions and speeds of one run with their limits.
- ``postures_figure``: the arm as a stick figure at several times from two viewpoints, with the
  human position and u (paper Fig. 4).
- ``posture_animation``: the posture over the run as a small GIF (≤ 60 frames).
- Contact safety (``analysis.contact.ContactRecomputed`` objects, recomputed from the bag):
  ``contact_figure`` (distance and reflected mass m_R at the closest point over time, the
  runs overlaid), ``approach_speed_figure`` (v_c against v_max over time, one panel per run,
  with the time ratio > 1 shaded) and ``permissible_speed_comparison_figure`` (v_max of two
  runs and their ratio: the paper's claim in the field's units).

Every function takes ``metrics.Recomputed`` objects (arrays on the joint-state time base).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")
VIEWS = (("side view (x–z)", 0, 2), ("top view (x–y)", 0, 1))


MAX_LINE_POINTS = 4000


def _every(size: int, limit: int = MAX_LINE_POINTS) -> slice:
    """A stride that keeps at most about ``limit`` points of a plotted line (display only)."""
    return slice(None, None, max(1, -(-size // limit)))


def _person_points(rec, limit: int = 1000):
    """The recorded human positions in time order (held per sample in ``rec.human``),
    at most about ``limit`` of them."""
    if rec.human is None:
        return None
    h = rec.human[np.isfinite(rec.human).all(axis=1)]
    return h[_every(len(h), limit)] if h.size else None


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def trajectory_figure(rec, path: Path, label: str = "") -> Path:
    """Paper Fig. 2: desired tip trajectory (a) in 3-D, (b) position, (c) velocity."""
    t, xd = rec.t, rec.x_desired
    ok = np.isfinite(xd).all(axis=1)
    t, xd, x = t[ok], xd[ok], rec.x[ok]
    vel = np.gradient(xd, t, axis=0) if t.size > 1 else np.zeros_like(xd)
    step = _every(t.size)
    t, xd, x, vel = t[step], xd[step], x[step], vel[step]
    fig = plt.figure(figsize=(14, 4.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(*xd.T, color="k", lw=1.5, label="desired")
    ax.plot(*x.T, color="tab:orange", lw=0.8, ls="--", label="recorded tip")
    if len(xd):
        ax.scatter(*xd[0], color="tab:green", s=20, label="start")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.set_title("(a) desired tip path")
    ax.legend(fontsize=7, loc="upper left")
    for k, (name, values, unit) in enumerate((("position", xd, "m"), ("velocity", vel, "m/s"))):
        axk = fig.add_subplot(1, 3, 2 + k)
        for i, axis in enumerate("xyz"):
            axk.plot(t, values[:, i], label=axis, color=COLORS[i])
        axk.set_xlabel("t [s]"), axk.set_ylabel(f"{name} [{unit}]")
        axk.set_title(f"({'bc'[k]}) desired {name}")
        axk.grid(alpha=0.3), axk.legend(fontsize=8)
    fig.suptitle(f"Desired task-space trajectory{f' ({label})' if label else ''}; "
                 f"source: {rec.desired_source.split(',')[0]}", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def error_objective_figure(runs, path: Path, transient: float = 2.0) -> Path:
    """Paper Fig. 3: (a) tip error, (b) uᵀJJᵀu, (c) ‖ė_N‖; ``runs`` = [(label, Recomputed)]."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for k, (label, rec) in enumerate(runs):
        color = COLORS[k % len(COLORS)]
        step = _every(rec.t.size)
        axes[0].plot(rec.t[step], rec.tip_error[step] * 1e3, color=color, lw=0.9, label=label)
        axes[1].plot(rec.t[step], rec.force_measure[step], color=color, lw=1.2, label=f"{label} (recomputed)")
        objective = rec.diagnostic("objective")
        if np.isfinite(objective).any() and not np.allclose(objective, rec.force_measure,
                                                            equal_nan=True):
            axes[1].plot(rec.t[step], objective[step], color=color, lw=0.8, ls=":",
                         label=f"{label} objective (diagnostics)")
        e_n = rec.diagnostic("subtask_error_norm")
        if np.isfinite(e_n).any():
            axes[2].plot(rec.t[step], e_n[step], color=color, lw=0.8, label=label)
    axes[0].set_ylabel("‖x_d − x‖ [mm]"), axes[0].set_title("(a) tip position error")
    axes[1].set_ylabel("uᵀJJᵀu [m²]"), axes[1].set_title("(b) objective: uᵀJJᵀu along u")
    axes[2].set_ylabel("‖ė_N‖ [rad/s]"), axes[2].set_title("(c) sub-task error (diagnostics)")
    axes[2].axvline(transient, color="gray", ls="--", lw=0.8)
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def joints_figure(rec, limits, path: Path, label: str = "") -> Path:
    """Joint positions (left) and speeds (right) with their limits (dashed red)."""
    n = rec.q.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.45 * n + 0.8), sharex=True)
    qd = rec.qd
    step = _every(rec.t.size)
    for j in range(n):
        ax = axes[j, 0]
        ax.plot(rec.t[step], rec.q[step, j], color=COLORS[0], lw=1.0)
        lo, hi = float(np.nanmin(rec.q[:, j])), float(np.nanmax(rec.q[:, j]))
        pad = max(0.1 * (hi - lo), 0.05)
        view = (lo - pad, hi + pad)
        for bound in (limits.lower[j], limits.upper[j]):
            if view[0] - 3 * pad <= bound <= view[1] + 3 * pad:
                ax.axhline(bound, color="tab:red", ls="--", lw=0.8)
                view = (min(view[0], bound - pad), max(view[1], bound + pad))
        ax.set_ylim(*view)
        margin = min(lo - limits.lower[j], limits.upper[j] - hi)
        ax.text(0.99, 0.05, f"limits ±{limits.upper[j]:.2f} rad, margin {margin:.2f}",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="tab:red")
        ax.set_ylabel(f"q{j + 1} [rad]", fontsize=8)
        ax = axes[j, 1]
        ax.plot(rec.t[step], qd[step, j], color=COLORS[2], lw=1.0)
        v = limits.velocity[j]
        ax.axhline(v, color="tab:red", ls="--", lw=0.8)
        ax.axhline(-v, color="tab:red", ls="--", lw=0.8)
        peak = float(np.nanmax(np.abs(qd[:, j]))) if qd.size else 0.0
        ax.set_ylim(-1.15 * max(v, peak), 1.15 * max(v, peak))
        ax.text(0.99, 0.05, f"max |q̇| {peak:.3f} of {v:.3f} rad/s", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=7, color="tab:red")
        ax.set_ylabel(f"q̇{j + 1} [rad/s]", fontsize=8)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("t [s]"), axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].set_title("joint positions"), axes[0, 1].set_title("joint speeds")
    if label:
        fig.suptitle(label, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _snapshot_indices(t, count: int) -> np.ndarray:
    if t.size == 0:
        return np.empty(0, dtype=int)
    targets = np.linspace(t[0], t[-1], count)
    return np.unique(np.clip(np.searchsorted(t, targets), 0, t.size - 1))


def _draw_arm(ax, points, i0, i1, color, alpha=1.0, lw=2.0, label=None):
    ax.plot(points[:, i0], points[:, i1], "-o", color=color, lw=lw, ms=3, alpha=alpha, label=label)


def _arrow_length(placements) -> float:
    return 0.25 * float(np.ptp(placements[:, [0, 2]], axis=0).max() or 1.0)


def postures_figure(rec, model, path: Path, label: str = "", count: int = 6,
                    times=None) -> Path:
    """Paper Fig. 4: stick figures at ``count`` times (or ``times`` [s]) from two viewpoints,
    with the desired path, the human position and u at the tip."""
    if times is None:
        idx = _snapshot_indices(rec.t, count)
    else:
        idx = np.unique([int(np.clip(np.searchsorted(rec.t, tk), 0, rec.t.size - 1)) for tk in times])
    placements = [model.joint_placements(rec.q[i]) for i in idx]
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    length = _arrow_length(placements[0]) if placements else 0.1
    path_points = rec.x_desired[np.isfinite(rec.x_desired).all(axis=1)]
    path_points = path_points[_every(len(path_points), 1000)]
    human = _person_points(rec)
    for ax, (title, i0, i1) in zip(axes, VIEWS):
        ax.plot(path_points[:, i0], path_points[:, i1], color="k", ls="--", lw=0.8,
                label="desired tip path")
        for k, (i, pts) in enumerate(zip(idx, placements)):
            color = cmap(k / max(1, len(idx) - 1))
            _draw_arm(ax, pts, i0, i1, color, label=f"t = {rec.t[i]:.1f} s")
            u = rec.u[i]
            ax.annotate("", xy=(pts[-1, i0] + length * u[i0], pts[-1, i1] + length * u[i1]),
                        xytext=(pts[-1, i0], pts[-1, i1]),
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.0))
        if human is not None:   # its path, and where it was at each snapshot
            ax.plot(human[:, i0], human[:, i1], color="tab:red", lw=0.8, alpha=0.5,
                    label="human path")
            labelled = False   # the first star drawn (none before the first human message)
            for k, i in enumerate(idx):
                if np.isfinite(rec.human[i]).all():
                    ax.plot(rec.human[i, i0], rec.human[i, i1], "*", ms=11, mec="tab:red",
                            color=cmap(k / max(1, len(idx) - 1)),
                            label=None if labelled else "human at each snapshot")
                    labelled = True
        ax.plot(0, 0, "s", color="gray", ms=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(title)
        ax.set_xlabel("xyz"[i0] + " [m]"), ax.set_ylabel("xyz"[i1] + " [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Arm postures{f' — {label}' if label else ''} (arrows: force direction u "
                 f"at the tip)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def posture_animation(rec, model, path: Path, label: str = "", frames: int = 60,
                      dpi: int = 60) -> Path:
    """The posture over the run as an animated GIF (≤ ``frames`` ≤ 60 frames, 10 fps).

    The static part (axes, desired path, human) is rendered once; each frame restores it and
    draws only the arm, u and the caption (blitting), then Pillow writes the GIF. A full
    redraw per frame (``FuncAnimation`` + ``PillowWriter``) spends most of its time laying out
    tick labels again."""
    from PIL import Image
    idx = _snapshot_indices(rec.t, min(frames, 60))
    placements = np.array([model.joint_placements(rec.q[i]) for i in idx])
    fig, axes = plt.subplots(1, 2, figsize=(7, 3.5), dpi=dpi)
    lines, arrows, stars = [], [], []
    allpts = placements.reshape(-1, 3)
    length = _arrow_length(placements[0])
    path_points = rec.x_desired[np.isfinite(rec.x_desired).all(axis=1)]
    path_points = path_points[_every(len(path_points), 500)]
    human = _person_points(rec)
    if human is not None:
        allpts = np.vstack([allpts, human])
    for ax, (title, i0, i1) in zip(axes, VIEWS):
        ax.plot(path_points[:, i0], path_points[:, i1], color="k", ls="--", lw=0.6)
        if human is not None:
            ax.plot(human[:, i0], human[:, i1], color="tab:red", lw=0.6, alpha=0.5)
        pad = length + 0.05
        ax.set_xlim(allpts[:, i0].min() - pad, allpts[:, i0].max() + pad)
        ax.set_ylim(allpts[:, i1].min() - pad, allpts[:, i1].max() + pad)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=8)
        ax.tick_params(labelsize=6)
        lines.append(ax.plot([], [], "-o", color=COLORS[0], lw=2, ms=3, animated=True)[0])
        arrows.append(ax.plot([], [], color="tab:red", lw=1.2, animated=True)[0])
        stars.append(ax.plot([], [], "*", color="tab:red", ms=8, animated=True)[0])
    caption = fig.text(0.5, 0.97, "", ha="center", va="top", fontsize=8, animated=True)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for frame, i in enumerate(idx):
        canvas.restore_region(background)
        pts, u = placements[frame], rec.u[i]
        for line, arrow, star, ax, (_, i0, i1) in zip(lines, arrows, stars, axes, VIEWS):
            if rec.human is not None and np.isfinite(rec.human[i]).all():
                star.set_data([rec.human[i, i0]], [rec.human[i, i1]])
                ax.draw_artist(star)
            line.set_data(pts[:, i0], pts[:, i1])
            arrow.set_data([pts[-1, i0], pts[-1, i0] + length * u[i0]],
                           [pts[-1, i1], pts[-1, i1] + length * u[i1]])
            ax.draw_artist(line)
            ax.draw_artist(arrow)
        caption.set_text(f"{label}  t = {rec.t[i]:.1f} s  (red: force direction u)")
        fig.draw_artist(caption)
        images.append(Image.frombuffer("RGBA", canvas.get_width_height(),
                                       bytes(canvas.buffer_rgba())).convert("RGB")
                      .quantize(colors=64))
    plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0,
                   optimize=True)
    return path


# --------------------------------------------------------------------------- contact safety

def contact_figure(runs, path: Path) -> Path:
    """Distance [m] and reflected mass m_R [kg] at the closest point over time, runs overlaid
    (``runs``: [(name, ContactRecomputed)])."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for k, (name, crec) in enumerate(runs):
        step = _every(crec.t.size)
        color = COLORS[k % len(COLORS)]
        axes[0].plot(crec.t[step], crec.column("distance")[step], color=color, lw=1.0, label=name)
        axes[1].plot(crec.t[step], crec.column("reflected_mass")[step], color=color, lw=1.0,
                     label=name)
    axes[0].set_ylabel("closest distance arm–person [m]")
    axes[1].set_ylabel("reflected mass m_R [kg]")
    axes[1].set_yscale("log")   # a point moving nearly across u_c reflects ~1e7 kg
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3), ax.legend(fontsize=8)
    fig.suptitle("Contact: closest pair and reflected mass (recomputed from the joint states; "
                 "an estimate, not a certified safety function)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def approach_speed_figure(runs, path: Path) -> Path:
    """v_c (approach speed of the closest point) against v_max (ISO/TS 15066 permissible
    speed) over time, one panel per run; samples with v_c/v_max > 1 shaded."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 2.8 * len(runs) + 0.6), sharex=True,
                             squeeze=False)
    for ax, (name, crec) in zip(axes[:, 0], runs):
        step = _every(crec.t.size)
        t = crec.t[step]
        ax.plot(t, crec.column("permissible_speed")[step], color="tab:green", lw=1.2,
                label="v_max (permissible)")
        ax.plot(t, crec.column("approach_speed")[step], color="tab:blue", lw=1.0,
                label="v_c (approach speed)")
        over = np.nan_to_num(crec.column("speed_ratio")[step]) > 1.0
        if over.any():
            ax.fill_between(t, 0, 1, where=over, color="tab:red", alpha=0.2,
                            transform=ax.get_xaxis_transform(), label="v_c > v_max")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel("speed [m/s]"), ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3), ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Approach speed of the closest point against the permissible speed", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def permissible_speed_comparison_figure(name_a: str, a, name_b: str, b, path: Path) -> Path:
    """v_max of two runs over time and their ratio a/b (b interpolated onto a's samples)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    va, vb = a.column("permissible_speed"), b.column("permissible_speed")
    for k, (name, crec, v) in enumerate(((name_a, a, va), (name_b, b, vb))):
        step = _every(crec.t.size)
        axes[0].plot(crec.t[step], v[step], color=COLORS[k], lw=1.0, label=name)
    ok = ~np.isnan(vb)
    if ok.sum() >= 2:
        ratio = va / np.interp(a.t, b.t[ok], vb[ok])
        step = _every(a.t.size)
        axes[1].plot(a.t[step], ratio[step], color="k", lw=1.0)
    axes[1].axhline(1.0, color="tab:red", ls="--", lw=0.8)
    axes[0].set_ylabel("permissible speed v_max [m/s]")
    axes[1].set_ylabel(f"v_max {name_a} / {name_b}")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Permissible approach speed (ISO/TS 15066 transient contact) of the two runs",
                 fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
