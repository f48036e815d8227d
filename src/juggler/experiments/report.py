"""The report of ``juggler reproduce``: one run of the paper's protocol beside the paper.

``write_report(results, hit_rows, out_dir)`` writes to ``out_dir``:

- ``report.md``: a header (world, seed, run time, version), the run's checks with ✓/✗, and every
  table of the paper with this run's numbers beside the paper's (``juggler.experiments.paper``):
  bounce variability, the first hit (Figure 2), the second hit (section 3.2), the juggling
  statistics of the three conditions, the state-based polynomial and the error maps (Figure 5),
  with the figures embedded by relative links;
- ``first_hit_errors.png`` (cf. Figure 3), ``second_hit_errors.png`` (cf. Figure 4),
  ``error_maps.png`` (cf. Figure 5) and ``hits_per_run.png``;
- ``results.json``: ``results`` as given (indent 2);
- ``hits.csv``: one line per hit from ``hit_rows``, the columns those of the first row.

A section whose data is missing from ``results`` is reported as not run and its figure is left
out. Figures are drawn on matplotlib's Agg backend through ``matplotlib.figure.Figure`` (no
pyplot state, no display needed).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from juggler.experiments import paper

COMPONENTS: tuple[str, ...] = ("x", "y", "z")
"""Components of the task vector: landing x, landing y (m) and apex height z (m)."""

CONDITIONS: tuple[str, ...] = ("none", "constant", "state_based")
"""The juggling conditions, in the paper's order."""

FILES: dict[str, str] = {
    "report": "report.md",
    "results": "results.json",
    "hits": "hits.csv",
    "first_hit_errors": "first_hit_errors.png",
    "second_hit_errors": "second_hit_errors.png",
    "error_maps": "error_maps.png",
    "hits_per_run": "hits_per_run.png",
}
"""File name of every output, by the name ``write_report`` returns it under."""

_DASH = "–"
_TERM_LABELS = {"1": "1", "x": "x", "y": "y", "xy": "xy", "x2": "x²", "y2": "y²"}
_FIGURE_DPI = 120


# --------------------------------------------------------------------------------------------
# Entry point


def write_report(results: dict, hit_rows: list[dict], out_dir: str | Path) -> dict[str, Path]:
    """Write report.md, figures, results.json and hits.csv; return {name: path}.

    Parameters
    ----------
    results
        The machine-readable results of one run of the protocol (plain JSON types; see the
        module docstring of ``juggler.experiments.report`` and ``juggler reproduce``). Missing
        sections (a juggling condition, ``error_maps``, ...) are reported as not run.
    hit_rows
        One dict per hit; the columns of ``hits.csv`` are the keys of the first row, in order.
    out_dir
        Output folder, created if needed; existing files of the same names are overwritten.

    Returns
    -------
    dict
        ``{name: path}`` for every file written; names are the keys of ``FILES``. A figure
        whose data is missing is not written and not returned.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}

    paths["results"] = write_results_json(results, out / FILES["results"])
    paths["hits"] = write_hits_csv(hit_rows, out / FILES["hits"])

    sigma_run = _run_sigma(results)
    first = results.get("first_hit") or {}
    if _iterations(first):
        paths["first_hit_errors"] = plot_learning_errors(
            first, out / FILES["first_hit_errors"],
            title="Learning the first hit (cf. the paper's Figure 3)",
            sigma_m=sigma_run, paper_rows=paper.FIRST_HIT_ROWS,
        )
    second = results.get("second_hit") or {}
    if _iterations(second):
        paths["second_hit_errors"] = plot_learning_errors(
            second, out / FILES["second_hit_errors"],
            title="Learning the second hit (cf. the paper's Figure 4)",
            sigma_m=sigma_run, paper_rows=None,
        )
    maps = results.get("error_maps")
    if maps:
        paths["error_maps"] = plot_error_maps(maps, out / FILES["error_maps"])
    if _conditions(results.get("juggling") or {}):
        paths["hits_per_run"] = plot_hits_per_run(
            results["juggling"], out / FILES["hits_per_run"]
        )

    figures = {name: path.name for name, path in paths.items() if path.suffix == ".png"}
    report = out / FILES["report"]
    report.write_text(render_markdown(results, figures), encoding="utf-8")
    return {"report": report, **paths}


def write_results_json(results: Mapping, path: str | Path) -> Path:
    """Dump ``results`` to ``path`` as JSON with indent 2.

    Plain JSON types are written as given. Numpy scalars and arrays are converted to numbers
    and lists, and NaN or infinite floats to ``null``, so that the file stays standard JSON.
    """
    path = Path(path)
    with path.open("w", encoding="utf-8") as f:
        json.dump(_json_safe(results), f, indent=2, allow_nan=False)
        f.write("\n")
    return path


def write_hits_csv(hit_rows: Sequence[Mapping], path: str | Path) -> Path:
    """Write one CSV line per hit; the columns are the keys of the first row, in order.

    Keys missing from a later row are left blank and keys the first row lacks are dropped. With
    no rows the file is empty.
    """
    path = Path(path)
    with path.open("w", encoding="utf-8", newline="") as f:
        if hit_rows:
            writer = csv.DictWriter(f, fieldnames=list(hit_rows[0]), restval="",
                                    extrasaction="ignore")
            writer.writeheader()
            writer.writerows(hit_rows)
    return path


# --------------------------------------------------------------------------------------------
# Markdown


def render_markdown(results: Mapping, figures: Mapping[str, str] | None = None) -> str:
    """Return the text of ``report.md``; ``figures`` maps figure names to relative links."""
    figures = dict(figures or {})
    parts = [
        _header_section(results),
        _checks_section(results.get("checks") or []),
        _bounce_section(results.get("bounce_variability")),
        _first_hit_section(results.get("first_hit"), _run_sigma(results), figures),
        _second_hit_section(results.get("second_hit"), _run_sigma(results), figures),
        _juggling_section(results, figures),
        _state_model_section(results.get("state_model")),
        _error_maps_section(results.get("error_maps"), figures),
        _footer_section(),
    ]
    return "\n\n".join(p.strip("\n") for p in parts) + "\n"


def _header_section(results: Mapping) -> str:
    lines = [
        "# Task-level learning of juggling: a reproduction of Aboaf, Drucker & Atkeson (1989)",
        "",
        "One run of the paper's protocol by `juggler reproduce`, every table beside the paper's "
        "numbers. Positions in metres, paddle coordinates; the task vector is (x, y, z) = where "
        "the ball lands next on the paddle and how high it rises; error = result − target.",
        "",
        *_table(
            ["world", "seed", "run time", "juggler version"],
            [[f"`{results.get('world', _DASH)}`", _int(results.get("seed")),
              _duration(results.get("elapsed_s")), str(results.get("juggler_version", _DASH))]],
        ),
    ]
    return "\n".join(lines)


def _checks_section(checks: Sequence[Mapping]) -> str:
    lines = ["## Checks", ""]
    if not checks:
        lines.append("No checks were recorded for this run.")
        return "\n".join(lines)
    rows = [["✓" if c.get("passed") else "✗", str(c.get("name", "")), str(c.get("target", "")),
             str(c.get("measured", ""))] for c in checks]
    lines += _table(["", "check", "target", "measured"], rows, align="clll")
    passed = sum(bool(c.get("passed")) for c in checks)
    lines += ["", f"**{passed} of {len(checks)} checks passed.** Each target restates a shape "
              "the paper reports (signs, orderings, rough ratios), not its digits."]
    return "\n".join(lines)


def _bounce_section(bounce: Mapping | None) -> str:
    lines = ["## 1. Bounce variability (drop test)", ""]
    if not bounce:
        lines.append("The drop test was not run.")
        return "\n".join(lines)
    sx, sy = (list(bounce.get("landing_std_m") or []) + [None, None])[:2]
    sz = bounce.get("apex_std_m")
    height = bounce.get("height_m", paper.DROP_HEIGHT_M)
    lines += [
        f"The ball is dropped from {_num(height, 2)} m onto the still, level paddle, "
        f"{_int(bounce.get('drops'))} drops (the paper: from {paper.DROP_HEIGHT_M} m); "
        "standard deviation of where it lands next and of how high it bounces.",
        "",
    ]
    rows = []
    labels = ("σx, next landing x (m)", "σy, next landing y (m)", "σz, bounce apex z (m)")
    for label, run, ref in zip(labels, (sx, sy, sz), paper.BOUNCE_STD_M, strict=True):
        rows.append([label, _num(run), _num(ref, 2), _ratio(run, ref)])
    lines += _table(["quantity", "this run", "paper", "this run / paper"], rows, align="lrrr")
    lines += ["", "Compare each σ with the paper's: they are the noise floor, and one σ is the "
              "threshold below which a learned hit's error counts as converged (section 3.1)."]
    return "\n".join(lines)


def _first_hit_section(first: Mapping | None, sigma: Sequence[float],
                       figures: Mapping[str, str]) -> str:
    lines = ["## 2. Learning the first hit (the paper's Figures 2 and 3)", ""]
    iterations = _iterations(first)
    target = _vec(paper.TARGET, 1)
    if not iterations:
        lines.append("The first-hit learning was not run.")
    else:
        trials = _trials_text(iterations)
        lines += [
            f"The ball falls from the solenoid; target {target}: land at the paddle centre after "
            f"rising 1.0 m. Constant-correction learning (equations 4-6), {trials} trials "
            f"averaged per iteration (the paper: {paper.FIRST_HIT_TRIALS}).",
            "",
            *_table(
                ["", "this run", "paper"],
                [["iterations", str(len(iterations)), str(len(paper.FIRST_HIT_ROWS))],
                 ["error before learning (m)", _vec(_error(iterations[0])),
                  _vec(paper.FIRST_HIT_ROWS[0].error, 2)],
                 ["learned aim (m)", _vec(first.get("learned_aim")),
                  _vec(paper.FIRST_HIT_LEARNED_AIM, 2)],
                 ["converged (every error component < 1σ)", _yes_no(first.get("converged")),
                  "yes"]],
                align="lll",
            ),
            "",
            "**This run**",
            "",
            *_iteration_table(iterations, sigma),
            "",
            f"**The paper, Figure 2** ({paper.FIRST_HIT_TRIALS} trials per iteration; the last "
            "result is restored as target + error)",
            "",
            *_table(
                ["iteration", "aim (m)", "result (m)", "error (m)"],
                [[str(i), _vec(r.aim, 2), _vec(r.result, 2), _vec(r.error, 2)]
                 for i, r in enumerate(paper.FIRST_HIT_ROWS, start=1)],
                align="rlll",
            ),
            "",
            "Compare the signs of the first error (the paper: −x, +y, +z, i.e. forward, to the "
            "left and too high), the number of iterations until every component is within 1σ, "
            "and the learned aim (the paper's aims backward, to the right and low).",
        ]
    lines += _figure_link(figures, "first_hit_errors",
                          "x, y, z error of the first hit per learning iteration")
    return "\n".join(lines)


def _second_hit_section(second: Mapping | None, sigma: Sequence[float],
                        figures: Mapping[str, str]) -> str:
    lines = ["## 3. Learning the second hit (the paper's section 3.2, Figure 4)", ""]
    iterations = _iterations(second)
    if not iterations:
        lines.append("The second-hit learning was not run.")
    else:
        lines += [
            "The ball comes down from the first hit's 1.0 m bounce; same target, learning starts "
            "from the first hit's learned aim. The paper tabulates only the start and final aims "
            f"and the number of iterations; trials per iteration here: {_trials_text(iterations)}"
            " (the paper: 1 for seven iterations, then 3).",
            "",
            *_table(
                ["", "this run", "paper"],
                [["start aim (m)", _vec(iterations[0].get("aim")),
                  _vec(paper.SECOND_HIT_START_AIM, 2)],
                 ["error at the start aim (m)", _vec(_error(iterations[0])), _DASH],
                 ["iterations", str(len(iterations)), f"~{paper.SECOND_HIT_ITERATIONS}"],
                 ["final aim (m)", _vec(second.get("learned_aim")),
                  _vec(paper.SECOND_HIT_FINAL_AIM, 2)],
                 ["converged (every error component < 1σ)", _yes_no(second.get("converged")),
                  "yes"]],
                align="lll",
            ),
            "",
            "**This run**",
            "",
            *_iteration_table(iterations, sigma),
            "",
            "Compare: the first hit's aim should not transfer (an error above 1σ at the start "
            "aim), and the final aim should differ from the first hit's learned aim, as the "
            "paper's (0.06, −0.12, 0.84) differs from (0.13, −0.16, 0.67).",
        ]
    lines += _figure_link(figures, "second_hit_errors",
                          "x, y, z error of the second hit per learning iteration")
    return "\n".join(lines)


def _juggling_section(results: Mapping, figures: Mapping[str, str]) -> str:
    lines = ["## 4. Juggling: consecutive hits per run (the paper's sections 3 and 4)", ""]
    juggling = results.get("juggling") or {}
    conditions = _conditions(juggling)
    lines += ["Hits per run until the ball is hit out of reach, under the three conditions: no "
              "learning (aim = target), the learned constant first- and second-hit aims, and "
              "the state-based polynomial correction Δaim(x, y).", ""]
    rows = []
    for cond in (*CONDITIONS, *(c for c in conditions if c not in CONDITIONS)):
        label = paper.CONDITION_LABELS.get(cond, cond)
        ref = paper.JUGGLING.get(cond)
        ref_cells = ([_int(ref.runs), ("~" if ref.approximate else "") + _num(ref.mean, 0),
                      _int(ref.min), _int(ref.max)] if ref else [_DASH] * 4)
        if cond in conditions:
            stats = _juggling_stats(juggling[cond])
            run_cells = [_int(stats["runs"]), _num(stats["mean"], 2), _int(stats["min"]),
                         _int(stats["max"])]
        else:
            run_cells = ["not run", _DASH, _DASH, _DASH]
        rows.append([label, *run_cells, *ref_cells])
    lines += _table(["condition", "runs", "mean", "min", "max", "paper runs", "paper mean",
                     "paper min", "paper max"], rows, align="lrrrrrrrr")
    ratios = []
    for num, den in (("constant", "none"), ("state_based", "constant"), ("state_based", "none")):
        run = _ratio_value(_mean_of(juggling, num), _mean_of(juggling, den))
        ref = _ratio_value(paper.JUGGLING[num].mean, paper.JUGGLING[den].mean)
        ratios.append(f"{paper.CONDITION_LABELS[num]} / {paper.CONDITION_LABELS[den]}: "
                      f"{_num(run, 1)}× (paper {_num(ref, 1)}×)")
    lines += ["", "Ratios of the mean hits per run: " + "; ".join(ratios) + ".", "",
              "Compare the ordering no learning < constant < state-based and the rough ratios of "
              "the means (the paper: about 2 → 8 → 21), not the digits; a lone run's count is "
              "noisy, so look at the means and the spread."]
    lines += _other_seeds(results)
    lines += _figure_link(figures, "hits_per_run", "hits per run for each condition")
    return "\n".join(lines)


def seed_summary(results: Mapping) -> dict:
    """One protocol run in a row of the other-seeds table: the first hit before learning, the
    three juggling means, the state model's R², and which checks failed."""
    juggling = results.get("juggling") or {}
    first = results.get("first_hit") or {}
    iterations = first.get("iterations") or []
    model = results.get("state_model") or {}
    r2 = model.get("r2") or {}
    checks = results.get("checks") or []
    return {
        "seed": results.get("seed"),
        "first_hit_error": iterations[0].get("error") if iterations else None,
        "first_hit_iterations": len(iterations) if iterations else None,
        **{f"{c}_mean": _mean_of(juggling, c) for c in ("none", "constant", "state_based")},
        "state_r2": [r2.get(a) for a in "xyz"] if r2 else None,
        "checks_passed": sum(bool(c.get("passed")) for c in checks),
        "checks": len(checks),
        "failed_checks": [c.get("name") for c in checks if not c.get("passed")],
    }


def _other_seeds(results: Mapping) -> list[str]:
    others = results.get("other_seeds") or []
    if not others:
        return []
    keys = ("none_mean", "constant_mean", "state_based_mean")
    rows_data = [(f"{_int(results.get('seed'))} (this run)", seed_summary(results))]
    rows_data += [(_int(o.get("seed")), o) for o in others]

    def passed(d: Mapping) -> str:
        if d.get("checks") is None:
            return _DASH
        text = f"{_int(d.get('checks_passed'))} of {_int(d.get('checks'))}"
        failed = d.get("failed_checks")
        return text + (f" (failed: {'; '.join(map(str, failed))})" if failed else "")

    rows = [[seed, _vec(d.get("first_hit_error"), 2), _int(d.get("first_hit_iterations")),
             *(_num(_finite_or_none(d.get(k)), 2) for k in keys),
             ", ".join(_num(v, 2) for v in d["state_r2"]) if d.get("state_r2") else _DASH,
             passed(d)]
            for seed, d in rows_data]
    means = []
    for k in keys:
        vals = [v for _, d in rows_data if (v := _finite_or_none(d.get(k))) is not None]
        means.append(_num(float(np.mean(vals)), 2) if vals else _DASH)
    rows.append(["**mean over seeds**", "", "", *means, "", ""])
    return ["", "### The same protocol with other seeds", "",
            *_table(["seed", "first-hit error before learning", "first-hit iterations",
                     "no learning", "constant", "state-based", "R² x, y, z", "checks passed"],
                    rows, align="llrrrrll"),
            "", "Compare: the ordering of the three conditions should hold for every seed, not "
            "only for the seed reported above."]


def _state_model_section(model: Mapping | None) -> str:
    lines = ["## 5. The state-based correction Δaim(x, y) (the paper's section 4)", ""]
    terms = list(paper.STATE_MODEL_TERMS)
    header = ["component", "source", *(_TERM_LABELS.get(t, t) for t in terms), "R²"]
    lines += ["Δaim_c(x, y) = b₀ + b_x·x + b_y·y + b_xy·xy + b_x²·x² + b_y²·y², fitted by "
              "least squares per component c to the errors of the constant-correction runs, "
              "(x, y) the point on the paddle the ball is hit from (m)."]
    if not model:
        lines += ["", "The state-based model was not fitted in this run.", ""]
    else:
        excluded = model.get("rim_hits_excluded")
        rim = (f"; {_int(excluded)} hits predicted over the paddle's rim were left out, the "
               "flat-paddle models do not cover them" if excluded else "")
        lines += ["", f"Fitted to {_int(model.get('n_samples'))} hits (the paper: "
                  f"{paper.STATE_MODEL_SAMPLES}){rim}.", ""]
    rows = []
    run_terms = list((model or {}).get("terms") or terms)
    coefficients = (model or {}).get("coefficients") or {}
    r2 = (model or {}).get("r2") or {}
    for c in COMPONENTS:
        if model:
            by_term = dict(zip(run_terms, coefficients.get(c) or [], strict=False))
            rows.append([f"Δaim_{c}", "this run", *(_num(by_term.get(t)) for t in terms),
                         _num(r2.get(c), 2)])
        rows.append([f"Δaim_{c}", "paper", *(_num(v) for v in paper.STATE_MODEL_COEFFICIENTS[c]),
                     _num(paper.STATE_MODEL_R2[c], 2)])
    lines += _table(header, rows, align="ll" + "r" * (len(terms) + 1))
    lines += ["", "Compare the R² per component (the paper: x 0.24 < y 0.60 < z 0.76, where the "
              "ball is hit from predicts the x error least) and the constant terms; the other "
              "coefficients reflect this world's model errors and need not match in digits."]
    return "\n".join(lines)


def _error_maps_section(maps: Mapping | None, figures: Mapping[str, str]) -> str:
    lines = ["## 6. Errors over the paddle before and after learning (the paper's Figure 5)", ""]
    if not maps:
        lines.append("The error maps were not measured in this run.")
        return "\n".join(lines)
    edges = np.asarray(maps.get("edges_m") or paper.ERROR_MAP_EDGES_M, dtype=float)
    lines += [f"Mean error of the hits from each of {len(edges) - 1} × {len(edges) - 1} cells of "
              f"{_num(float(np.mean(np.diff(edges))), 3)} m over the paddle (the paper: 16 cells "
              f"of {paper.ERROR_MAP_CELL_M} m), before learning (constant correction) and after "
              "(state-based). Below, the count-weighted mean |cell error| and the range of the "
              "cell means (max − min).", ""]
    rows = []
    for c in COMPONENTS:
        cells = []
        for phase in ("before", "after"):
            mean_abs, spread = _map_summary(maps.get(phase) or {}, c)
            cells += [_num(mean_abs), _num(spread)]
        rows.append([c, *cells, paper.ERROR_MAP_NOTES[c]])
    counts = [_map_total(maps.get(phase) or {}) for phase in ("before", "after")]
    rows.append(["hits mapped", _int(counts[0]), "", _int(counts[1]), "",
                 f"{paper.STATE_MODEL_SAMPLES} hits before learning"])
    lines += _table(["component", "before: mean abs (m)", "before: range (m)",
                     "after: mean abs (m)", "after: range (m)", "the paper's reading"],
                    rows, align="lrrrrl")
    lines += ["", "Compare: before learning the errors should depend on where the ball is hit "
              "(a large range); after learning they should be smaller and more uniform (the "
              f"paper: {paper.ERROR_MAP_NOTES['after']}). Grey cells in the figure are empty."]
    lines += _figure_link(figures, "error_maps",
                          "x, y, z error per paddle cell before and after learning")
    return "\n".join(lines)


def _footer_section() -> str:
    return ("---\n\nThe paper's numbers are kept in `juggler.experiments.paper`; this run's "
            "machine-readable results are in [results.json](results.json) and every hit is a "
            "line of [hits.csv](hits.csv).")


def _iteration_table(iterations: Sequence[Mapping], sigma: Sequence[float]) -> list[str]:
    rows = []
    for i, it in enumerate(iterations, start=1):
        err = _error(it)
        rows.append([str(i), _int(it.get("trials")), _vec(it.get("aim")), _vec(it.get("result")),
                     _vec(err), _within(err, sigma)])
    sig = ", ".join(f"σ{c} = {_num(s)}" for c, s in zip(COMPONENTS, sigma, strict=True))
    return [*_table(["iteration", "trials", "aim (m)", "result (m)", "error (m)",
                     "within 1σ"], rows, align="rrllll"),
            "", f"1σ is this run's bounce variability ({sig} m); "
            "\"no (…)\" names the components outside it."]


def _figure_link(figures: Mapping[str, str], name: str, alt: str) -> list[str]:
    if name not in figures:
        return []
    return ["", f"![{alt}]({figures[name]})"]


# --------------------------------------------------------------------------------------------
# Figures


def _new_figure(**kwargs: Any):
    """A matplotlib Figure on the Agg backend, outside pyplot's figure registry."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(layout="constrained", **kwargs)


def plot_learning_errors(section: Mapping, path: str | Path, *, title: str,
                         sigma_m: Sequence[float] = paper.BOUNCE_STD_M,
                         paper_rows: Sequence[paper.PaperIteration] | None = None) -> Path:
    """Plot the x, y, z error per learning iteration with the ±1σ bounce band (Figures 3, 4).

    ``section`` has the shape of ``results["first_hit"]``; ``paper_rows``, if given, are drawn
    dashed for comparison; the paper's σ is drawn dotted where it differs from ``sigma_m``.
    """
    from matplotlib.ticker import MaxNLocator

    path = Path(path)
    iterations = _iterations(section)
    errors = _float_array([_error(it) for it in iterations], (len(iterations), 3))
    steps = np.arange(1, len(iterations) + 1)
    fig = _new_figure(figsize=(6.4, 7.2))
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
            ax.plot(np.arange(1, len(ref) + 1), ref, "s--", color="0.45", ms=5,
                    label="paper")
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
    fig.savefig(path, dpi=_FIGURE_DPI)
    return path


def plot_error_maps(maps: Mapping, path: str | Path) -> Path:
    """Draw Figure 5: rows x, y, z error, columns before/after learning, over the paddle cells.

    ``maps`` has the shape of ``results["error_maps"]`` (``map[ix][iy]``, ``None`` or NaN for an
    empty cell). Each row shares a symmetric colour scale centred at zero; empty cells are grey.
    """
    import matplotlib
    from matplotlib.patches import Rectangle

    path = Path(path)
    phases = ("before", "after")
    grids = {(p, c): _map_grid((maps.get(p) or {}).get(c)) for p in phases for c in COMPONENTS}
    counts = {p: _map_grid((maps.get(p) or {}).get("count")) for p in phases}
    n = max((g.shape[0] for g in grids.values() if g.size), default=4)
    edges = np.asarray(maps.get("edges_m") or paper.ERROR_MAP_EDGES_M, dtype=float)
    if edges.shape != (n + 1,):
        edges = np.linspace(-0.25, 0.25, n + 1)
    cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="0.78")
    half = paper.PADDLE_SIDE_M / 2

    fig = _new_figure(figsize=(8.6, 10.4))
    axes = fig.subplots(3, 2, sharex=True, sharey=True)
    for r, comp in enumerate(COMPONENTS):
        values = np.concatenate([grids[(p, comp)].ravel() for p in phases])
        finite = np.abs(values[np.isfinite(values)])
        vmax = float(finite.max()) if finite.size and finite.max() > 0 else 0.01
        mesh = None
        for col, phase in enumerate(phases):
            ax = axes[r, col]
            ax.set_facecolor("0.78")
            grid = grids[(phase, comp)]
            if grid.shape != (n, n):
                grid = np.full((n, n), np.nan)
            mesh = ax.pcolormesh(edges, edges, np.ma.masked_invalid(grid.T), cmap=cmap,
                                 vmin=-vmax, vmax=vmax, edgecolors="white", linewidth=0.6)
            count = counts[phase]
            for ix in range(n):
                for iy in range(n):
                    cx = 0.5 * (edges[ix] + edges[ix + 1])
                    cy = 0.5 * (edges[iy] + edges[iy + 1])
                    v = grid[ix, iy]
                    k = int(count[ix, iy]) if count.shape == (n, n) and np.isfinite(
                        count[ix, iy]) else None
                    if np.isfinite(v):
                        text = f"{v:+.2f}" if round(v, 2) != 0 else "0.00"
                        text += f"\nn={k}" if k is not None else ""
                        color = "white" if abs(v) > 0.6 * vmax else "black"
                    else:
                        text, color = "empty", "0.35"
                    ax.text(cx, cy, text, ha="center", va="center", fontsize=7, color=color)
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
    fig.savefig(path, dpi=_FIGURE_DPI)
    return path


def plot_hits_per_run(juggling: Mapping, path: str | Path) -> Path:
    """Box and strip plot of hits per run per condition, means marked, the paper's beside."""
    path = Path(path)
    conditions = _conditions(juggling)
    order = [c for c in CONDITIONS if c in conditions] + [c for c in conditions
                                                           if c not in CONDITIONS]
    rng = np.random.default_rng(0)  # jitter of the strip plot only
    fig = _new_figure(figsize=(7.2, 4.8))
    ax = fig.subplots()
    labels_done: set[str] = set()

    def once(label: str) -> str | None:
        if label in labels_done:
            return None
        labels_done.add(label)
        return label

    for i, cond in enumerate(order):
        stats = _juggling_stats(juggling[cond])
        hits = np.asarray(stats["hits"], dtype=float)
        if hits.size:
            ax.boxplot(hits, positions=[i], widths=0.45, showfliers=False,
                       medianprops={"color": "tab:orange"})
            jitter = rng.uniform(-0.12, 0.12, hits.size)
            ax.scatter(i + jitter, hits, s=14, alpha=0.6, color="tab:blue", zorder=3,
                       label=once("one run"))
        if stats["mean"] is not None:
            ax.scatter([i], [stats["mean"]], marker="D", s=60, color="tab:red", zorder=4,
                       label=once("mean, this run"))
        ref = paper.JUGGLING.get(cond)
        if ref is not None:
            x = i + 0.36
            low = ref.min if ref.min is not None else ref.mean
            high = ref.max if ref.max is not None else ref.mean
            ax.vlines(x, low, high, color="0.3", lw=1.5, label=once("paper: min–max"))
            ends = [v for v in (ref.min, ref.max) if v is not None]
            ax.scatter([x] * len(ends), ends, marker="_", s=120, color="0.3")
            ax.scatter([x], [ref.mean], marker="*", s=140, color="black", zorder=4,
                       label=once("paper: mean"))
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([f"{paper.CONDITION_LABELS.get(c, c)}\n"
                        f"({_juggling_stats(juggling[c])['runs']} runs)" for c in order])
    ax.set_xlim(-0.6, len(order) - 0.3)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("consecutive hits per run")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title("Hits per juggling run, this run beside the paper")
    fig.savefig(path, dpi=_FIGURE_DPI)
    return path


# --------------------------------------------------------------------------------------------
# Helpers


def _iterations(section: Mapping | None) -> list[Mapping]:
    if not section:
        return []
    return list(section.get("iterations") or [])


def _conditions(juggling: Mapping) -> list[str]:
    return [c for c, v in juggling.items() if isinstance(v, Mapping)]


def _error(iteration: Mapping) -> Sequence[float] | None:
    """The iteration's error, or result − target when only the result was recorded."""
    err = iteration.get("error")
    if err is None and iteration.get("result") is not None:
        err = [_as_float(r) - t for r, t in zip(iteration["result"], paper.TARGET, strict=True)]
    return err


def _run_sigma(results: Mapping) -> tuple[float, float, float]:
    """This run's bounce σ (x, y, z) in m, falling back per component to the paper's."""
    bounce = results.get("bounce_variability") or {}
    landing = list(bounce.get("landing_std_m") or []) + [None, None]
    run = (landing[0], landing[1], bounce.get("apex_std_m"))
    out = []
    for v, ref in zip(run, paper.BOUNCE_STD_M, strict=True):
        f = _finite_or_none(v)
        out.append(f if f is not None and f > 0 else ref)
    return tuple(out)


def _juggling_stats(cond: Mapping) -> dict:
    hits = [int(h) for h in (cond.get("hits") or [])]
    mean = _finite_or_none(cond.get("mean"))
    if mean is None and hits:
        mean = float(np.mean(hits))
    lo = cond.get("min", min(hits) if hits else None)
    hi = cond.get("max", max(hits) if hits else None)
    return {"hits": hits, "runs": len(hits) if hits else cond.get("runs"), "mean": mean,
            "min": lo, "max": hi}


def _mean_of(juggling: Mapping, cond: str) -> float | None:
    if cond not in juggling or not isinstance(juggling[cond], Mapping):
        return None
    return _juggling_stats(juggling[cond])["mean"]


def _map_grid(cells: Any) -> np.ndarray:
    """A nested map (``None`` for empty) as a float array with NaN; empty array if missing."""
    if cells is None:
        return np.zeros((0, 0))
    return _float_array(cells, None)


def _map_summary(phase: Mapping, comp: str) -> tuple[float | None, float | None]:
    grid = _map_grid(phase.get(comp))
    if not grid.size or not np.isfinite(grid).any():
        return None, None
    ok = np.isfinite(grid)
    count = _map_grid(phase.get("count"))
    weights = (np.nan_to_num(count[ok]) if count.shape == grid.shape else np.ones(ok.sum()))
    if weights.sum() <= 0:
        weights = np.ones(ok.sum())
    mean_abs = float(np.average(np.abs(grid[ok]), weights=weights))
    return mean_abs, float(grid[ok].max() - grid[ok].min())


def _map_total(phase: Mapping) -> int | None:
    count = _map_grid(phase.get("count"))
    return int(np.nansum(count)) if count.size else None


def _float_array(values: Any, shape: tuple[int, ...] | None) -> np.ndarray:
    def conv(v: Any) -> Any:
        if isinstance(v, list | tuple | np.ndarray):
            return [conv(u) for u in v]
        return np.nan if v is None else _as_float(v)

    if values is None:
        return np.full(shape, np.nan) if shape else np.zeros((0, 0))
    rows = [np.full(3, np.nan) if v is None else v for v in values] if shape else values
    arr = np.asarray(conv(list(rows)), dtype=float)
    return arr.reshape(shape) if shape else arr


def _as_float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _finite_or_none(v: Any) -> float | None:
    if v is None:
        return None
    f = _as_float(v)
    return f if math.isfinite(f) else None


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _num(v: Any, digits: int = 3) -> str:
    f = _finite_or_none(v)
    if f is None:
        return _DASH
    text = f"{f:.{digits}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def _vec(v: Any, digits: int = 3) -> str:
    if v is None:
        return _DASH
    values = list(v)
    if not values or all(_finite_or_none(u) is None for u in values):
        return _DASH
    return "(" + ", ".join(_num(u, digits) for u in values) + ")"


def _int(v: Any) -> str:
    f = _finite_or_none(v)
    return _DASH if f is None else str(int(round(f)))


def _ratio_value(a: Any, b: Any) -> float | None:
    a, b = _finite_or_none(a), _finite_or_none(b)
    if a is None or b is None or b == 0:
        return None
    return a / b


def _ratio(a: Any, b: Any) -> str:
    r = _ratio_value(a, b)
    return _DASH if r is None else f"{r:.2f}"


def _yes_no(v: Any) -> str:
    return _DASH if v is None else ("yes" if v else "no")


def _within(err: Any, sigma: Sequence[float]) -> str:
    if err is None:
        return _DASH
    values = [_finite_or_none(e) for e in err]
    if any(v is None for v in values):
        return _DASH
    outside = [c for c, e, s in zip(COMPONENTS, values, sigma, strict=True) if abs(e) >= s]
    return "yes" if not outside else f"no ({', '.join(outside)})"


def _trials_text(iterations: Sequence[Mapping]) -> str:
    trials = [_int(it.get("trials")) for it in iterations]
    distinct = list(dict.fromkeys(trials))
    return distinct[0] if len(distinct) == 1 else ", ".join(trials)


def _duration(seconds: Any) -> str:
    s = _finite_or_none(seconds)
    if s is None:
        return _DASH
    if s < 60:
        return f"{s:.1f} s"
    minutes, sec = divmod(int(round(s)), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min {sec:02d} s"


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], align: str | None = None
           ) -> list[str]:
    """A GitHub Markdown table; ``align`` has one of ``l``, ``r``, ``c`` per column."""
    align = align or "l" * len(header)
    marks = {"l": "---", "r": "--:", "c": ":-:"}
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "|" + "|".join(marks[a] for a in align) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines
