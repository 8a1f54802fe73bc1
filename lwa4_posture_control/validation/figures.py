"""The scatter figure of ``lwa4 validate-contact``: simulated peak force against the
prediction that applies to each row, one colour per group, the identity line and ±2 %."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FIGURE_NAME = "force_predicted_vs_simulated.png"


def scatter_figure(rows, path: str | Path) -> Path:
    """Write the figure to ``path`` (PNG) and return it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .campaign import group_name

    ok = [row for row in rows if row["status"] == "ok"]
    fig, (ax, ax_ratio) = plt.subplots(1, 2, figsize=(11, 4.8))
    groups = {}
    for row in ok:
        groups.setdefault(group_name(row), []).append(row)
    for name, members in groups.items():
        predicted = np.array([r["predicted_force_controlled"] if r["controller"] == "on"
                              else r["predicted_force"] for r in members])
        simulated = np.array([r["simulated_peak_force"] for r in members])
        ax.scatter(predicted, simulated, s=12, label=name)
        ax_ratio.scatter(predicted, simulated / predicted, s=12, label=name)
    top = max([r["simulated_peak_force"] for r in ok] + [1.0]) * 1.05
    ax.plot([0, top], [0, top], color="black", lw=0.8)
    ax.set(xlabel="predicted peak force [N]", ylabel="simulated peak force (MuJoCo) [N]",
           title="Contact force: prediction vs simulated collision", xlim=(0, top), ylim=(0, top))
    for level, style in ((1.0, "-"), (1.02, "--"), (0.98, "--")):
        ax_ratio.axhline(level, color="black", lw=0.8, ls=style)
    ax_ratio.set(xlabel="predicted peak force [N]", ylabel="simulated / predicted [1]",
                 title="Ratio (dashed: ±2 %)")
    ax_ratio.legend(fontsize=7)
    fig.text(0.5, 0.005, "Simulated, not measured collisions. Not a certified safety function.",
             ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
