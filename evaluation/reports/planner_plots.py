"""Figures of the planner report: convergence curves, Fig. 12-style particle evolution and joint profiles."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {"pso": "tab:blue", "ipso": "tab:red"}


def _save(fig, path: Path) -> Path:
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path


def convergence(curves: dict, t_star: float, path: Path, title: str) -> Path:
    """Mean ± std (band) and min-max (light) of the best total time vs iteration, one problem, all seeds."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, c in curves.items():  # c: (seeds, N + 1)
        it = np.arange(c.shape[1])
        c = np.where(np.isfinite(c), c, np.nan)
        mean, std = np.nanmean(c, axis=0), np.nanstd(c, axis=0)
        ax.plot(it, mean, color=COLOURS.get(name), label=f"{name} mean ± std ({c.shape[0]} seeds)")
        ax.fill_between(it, mean - std, mean + std, color=COLOURS.get(name), alpha=0.25)
        ax.fill_between(it, np.nanmin(c, axis=0), np.nanmax(c, axis=0), color=COLOURS.get(name), alpha=0.08)
    ax.axhline(t_star, color="k", ls="--", lw=1, label=f"T* (exact) = {t_star:.4f} s")
    ax.axhline(1.01 * t_star, color="gray", ls=":", lw=1, label="T* + 1 %")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best feasible total time T [s]")
    ax.set_ylim(t_star * 0.995, t_star * 1.08)
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def gap_curves(gaps: dict, path: Path) -> Path:
    """Median and 10-90 % band of the relative gap (T − T*)/T* over all problems × seeds, log scale."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, g in gaps.items():  # (runs, N + 1)
        it = np.arange(g.shape[1])
        g = np.maximum(g, 1e-9)
        ax.semilogy(
            it, np.median(g, axis=0), color=COLOURS.get(name), label=f"{name} median ({g.shape[0]} runs)"
        )
        ax.fill_between(
            it, np.percentile(g, 10, axis=0), np.percentile(g, 90, axis=0), color=COLOURS.get(name), alpha=0.2
        )
    for level, lab in ((1e-2, "1 %"), (1e-3, "0.1 %")):
        ax.axhline(level, color="gray", ls=":", lw=1)
        ax.text(1, level * 1.1, lab, fontsize=8, color="gray")
    ax.set_xlabel("iteration")
    ax.set_ylabel("gap to T*  (T − T*) / T*")
    ax.set_title("Random pick-and-place problems: convergence to the exact optimum")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, path)


def particle_evolution(histories: dict, t_opt: np.ndarray, path: Path) -> Path:
    """Fig. 12(a)-style: every particle's t1, t2, t3 against iteration, one run per optimiser."""
    names = list(histories)
    fig, axes = plt.subplots(len(names), 3, figsize=(12, 3.2 * len(names)), squeeze=False)
    for row, name in enumerate(names):
        h = histories[name]  # (N + 1, M, 3)
        it = np.arange(h.shape[0])
        for d in range(3):
            ax = axes[row, d]
            ax.plot(it, h[:, :, d], color=COLOURS.get(name), lw=0.5, alpha=0.5)
            ax.axhline(t_opt[d], color="k", ls="--", lw=1)
            ax.set_title(f"{name}: t{d + 1} (exact optimum {t_opt[d]:.3f} s, dashed)", fontsize=9)
            ax.set_xlabel("iteration")
            ax.set_ylabel("segment time [s]")
            ax.grid(alpha=0.3)
    fig.suptitle("Particle position evolution of the segment times (fixed problem, seed 0)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, path)


def joint_profiles(before, after, limits, path: Path, rate_hz: float = 500.0) -> Path:
    """Fig. 12(b)-style: position, velocity, acceleration per joint, before vs after planning, limits drawn."""
    tb, qb, vb, ab = before.sample_at_rate(rate_hz)
    ta, qa, va, aa = after.sample_at_rate(rate_hz)
    J = qa.shape[1]
    fig, axes = plt.subplots(3, J, figsize=(3.0 * J, 8), sharex=True)
    rows = (("position [rad]", qb, qa, None), ("velocity [rad/s]", vb, va, limits.velocity))
    rows += (("acceleration [rad/s²]", ab, aa, limits.acceleration),)
    for r, (label, yb, ya, lim) in enumerate(rows):
        for j in range(J):
            ax = axes[r, j]
            ax.plot(tb, yb[:, j], color="gray", lw=1, label=f"before ({before.duration:.2f} s)")
            ax.plot(ta, ya[:, j], color="tab:red", lw=1.2, label=f"after ({after.duration:.2f} s)")
            if lim is not None:
                for s in (-1, 1):
                    ax.axhline(s * lim[j], color="k", ls="--", lw=0.8)
            for k in after.knots[1:-1]:
                ax.axvline(k, color="tab:red", ls=":", lw=0.6)
            if r == 0:
                ax.set_title(f"joint {j + 1}")
            if j == 0:
                ax.set_ylabel(label)
            if r == 2:
                ax.set_xlabel("time [s]")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("3-5-3 trajectory before (default durations) and after IPSO planning; dashed: limits")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, path)
