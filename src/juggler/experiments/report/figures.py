"""The report's figures, this run beside the paper's, as PNG files.

Each is a ``matplotlib.figure.Figure`` rendered by the Agg canvas: no pyplot state, no display
and no change to the backend of a program that imports juggler.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from juggler.experiments import paper
from juggler.experiments.plotting import new_figure
from juggler.experiments.protocol import CONDITIONS, ErrorMaps, LearningStage
from juggler.experiments.results import RunLengthStats, counted
from juggler.task import COMPONENTS

_DPI = 120


def plot_learning_errors(stage: LearningStage, path: str | Path, *, title: str,
                         sigma_m: Sequence[float],
                         paper_rows: Sequence[paper.PaperIteration] | None = None) -> Path:
    """Plot the x, y, z error per learning iteration within the ±1σ bounce band (the paper's
    Figures 3 and 4).

    ``sigma_m`` is this run's bounce σ (m); the paper's σ is drawn dotted where it differs by
    more than 2 %. ``paper_rows``, if given, are the paper's iterations, drawn dashed.
    """
    from matplotlib.ticker import MaxNLocator

    path = Path(path)
    errors = np.array([it.error for it in stage.iterations])
    steps = np.arange(1, len(errors) + 1)
    fig = new_figure(figsize=(6.4, 7.2))
    axes = fig.subplots(3, 1, sharex=True)
    for k, (ax, comp) in enumerate(zip(axes, COMPONENTS, strict=True)):
        s = float(sigma_m[k])
        ax.axhspan(-s, s, color="tab:green", alpha=0.2, lw=0,
                   label="±1σ bounce variability, this run")
        ref_s = paper.BOUNCE_STD_M[k]
        if not math.isclose(s, ref_s, rel_tol=0.02):
            for sign in (-1, 1):
                ax.axhline(sign * ref_s, color="tab:green", ls=":", lw=1.2,
                           label="±1σ, paper" if sign > 0 else None)
        ax.text(0.99, 0.96, f"1σ = {s:.3f} m (paper {ref_s:.2f} m)", transform=ax.transAxes,
                ha="right", va="top", fontsize="small", color="darkgreen")
        ax.axhline(0.0, color="black", lw=0.8)
        if paper_rows:
            ref = np.array([r.error[k] for r in paper_rows])
            ax.plot(np.arange(1, len(ref) + 1), ref, "s--", color="0.45", ms=5, label="paper")
        ax.plot(steps, errors[:, k], "o-", color="tab:blue", ms=6, label="this run")
        ax.set_ylabel(f"{comp} error (m)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("learning iteration")
    axes[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
    legend: dict[str, Any] = {}
    for ax in axes:  # one legend, with the entries of every panel (the paper's σ may differ)
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    fig.legend(legend.values(), legend.keys(), fontsize="small", loc="outside lower center",
               ncols=len(legend))
    fig.suptitle(title)
    fig.savefig(path, dpi=_DPI)
    return path


def plot_error_maps(maps: ErrorMaps, path: str | Path) -> Path:
    """Draw the paper's Figure 5: rows x, y, z error, columns before and after learning, each
    paddle cell coloured by its mean error and labelled with it and its number of hits.

    Each row shares a colour scale symmetric about zero; empty cells, and every cell of a
    phase that was not mapped, are grey.
    """
    import matplotlib
    from matplotlib.patches import Rectangle

    path = Path(path)
    phases = {"before": maps.before, "after": maps.after}
    edges = np.asarray(maps.edges_m)
    n = len(edges) - 1
    centres = 0.5 * (edges[:-1] + edges[1:])
    cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="0.78")
    half = paper.PADDLE_SIDE_M / 2

    fig = new_figure(figsize=(8.6, 10.4))
    axes = fig.subplots(3, 2, sharex=True, sharey=True)
    for r, comp in enumerate(COMPONENTS):
        grids = {p: np.full((n, n), np.nan) if m is None else m.mean[..., r]
                 for p, m in phases.items()}
        finite = np.abs(np.concatenate([g.ravel() for g in grids.values()]))
        finite = finite[np.isfinite(finite)]
        # A row of zeros or of empty cells still needs a non-degenerate colour scale.
        vmax = float(finite.max()) if finite.size and finite.max() > 0 else 0.01
        mesh = None
        for col, (phase, m) in enumerate(phases.items()):
            ax = axes[r, col]
            ax.set_facecolor("0.78")
            grid = grids[phase]
            mesh = ax.pcolormesh(edges, edges, np.ma.masked_invalid(grid.T), cmap=cmap,
                                 vmin=-vmax, vmax=vmax, edgecolors="white", linewidth=0.6)
            for ix in range(n):
                for iy in range(n):
                    v = grid[ix, iy]
                    if np.isfinite(v):
                        text = f"{v:+.2f}" if round(v, 2) != 0 else "0.00"
                        text += f"\nn={int(m.count[ix, iy])}"
                        color = "white" if abs(v) > 0.6 * vmax else "black"
                    else:
                        text, color = "empty", "0.35"
                    ax.text(centres[ix], centres[iy], text, ha="center", va="center",
                            fontsize=7, color=color)
            ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, ec="black",
                                   ls="--", lw=1.0))
            ax.set_aspect("equal")
            ax.set_xlim(edges[0], edges[-1])
            ax.set_ylim(edges[0], edges[-1])
            ax.set_title(f"{comp} error, {phase} learning", fontsize="medium")
            if r == 2:
                ax.set_xlabel("paddle x (m)")
            if col == 0:
                ax.set_ylabel("paddle y (m)")
        fig.colorbar(mesh, ax=axes[r, :], label=f"{comp} error (m)", shrink=0.95)
    fig.suptitle("Mean error per paddle cell before and after learning (cf. the paper's "
                 "Figure 5)\ndashed: the 0.46 m paddle; grey: no hits", fontsize="medium")
    fig.savefig(path, dpi=_DPI)
    return path


def plot_hits_per_run(juggling: Mapping[str, RunLengthStats], path: str | Path) -> Path:
    """Box and strip plot of the hits per run of each condition that was run, the mean with
    its 95 % confidence interval marked, and the paper's mean and range beside."""
    path = Path(path)
    order = [c for c in CONDITIONS if c in juggling]
    rng = np.random.default_rng(0)  # jitter of the strip plot only
    fig = new_figure(figsize=(7.2, 4.8))
    ax = fig.subplots()
    labels_done: set[str] = set()

    def once(label: str) -> str | None:
        if label in labels_done:
            return None
        labels_done.add(label)
        return label

    for i, cond in enumerate(order):
        stats = juggling[cond]
        hits = np.asarray(stats.hits, dtype=float)
        ax.boxplot(hits, positions=[i], widths=0.45, showfliers=False,
                   medianprops={"color": "tab:orange"})
        jitter = rng.uniform(-0.12, 0.12, hits.size)
        ax.scatter(i + jitter, hits, s=14, alpha=0.6, color="tab:blue", zorder=3,
                   label=once("one run"))
        if stats.ci95 is not None:
            ax.vlines(i - 0.3, *stats.ci95, color="tab:red", lw=1.5,
                      label=once("95 % CI of the mean"))
        ax.scatter([i], [stats.mean], marker="D", s=60, color="tab:red", zorder=4,
                   label=once("mean, this run"))
        ref = paper.JUGGLING[cond]
        x = i + 0.36
        if ref.min is not None and ref.max is not None:
            ax.vlines(x, ref.min, ref.max, color="0.3", lw=1.5, label=once("paper: min–max"))
        # Where the paper gives one end only (no learning: its maximum), only that end is
        # drawn: a bar from the mean would read as its minimum.
        ends = [v for v in (ref.min, ref.max) if v is not None]
        one_end = len(ends) == 1
        ax.scatter([x] * len(ends), ends, marker="_", s=120, color="0.3",
                   label=once("paper: " + ("maximum (no minimum given)" if ref.min is None
                                           else "minimum (no maximum given)"))
                   if one_end else None)
        ax.scatter([x], [ref.mean], marker="*", s=140, color="black", zorder=4,
                   label=once("paper: mean"))
    caps = {juggling[c].max_hits for c in order if juggling[c].capped_runs}
    for cap in sorted(caps):  # a run at the cap would have gone on: a lower bound
        ax.axhline(cap, color="0.5", ls="--", lw=1,
                   label=once("the cap (runs there are lower bounds)"))
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([f"{paper.CONDITION_LABELS[c]}\n({counted(juggling[c].runs, 'run')}"
                        + (f", {juggling[c].capped_runs} capped" if juggling[c].capped_runs
                           else "") + ")" for c in order])
    ax.set_xlim(-0.6, len(order) - 0.3)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("consecutive hits per run")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title("Hits per juggling run, this run beside the paper")
    fig.savefig(path, dpi=_DPI)
    return path
