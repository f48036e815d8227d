"""The text of ``report.md``: one section per table of the paper, this run's numbers beside
the paper's (``juggler.experiments.paper``), each section ending with what to compare."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from juggler.experiments import paper
from juggler.experiments.protocol import (
    CONDITIONS,
    SECOND_HIT_SINGLE_MAX_ITERATIONS,
    BounceVariability,
    LearningIteration,
    ProtocolResults,
    SeedSummary,
    StateModel,
    ratio_text,
)
from juggler.experiments.report.tables import (
    duration,
    integer,
    ratio,
    run_lengths,
    table,
)
from juggler.experiments.results import (
    DASH,
    RunLengthStats,
    interval_text,
    num,
    pooled_run_length_stats,
    session_interval_text,
    vec,
)
from juggler.learning import ErrorMap
from juggler.learning.stability import convergence_text
from juggler.task import COMPONENTS

_TERM_LABELS = {"1": "1", "x": "x", "y": "y", "xy": "xy", "x2": "x²", "y2": "y²"}


def render_markdown(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """Return the text of ``report.md``; ``figures`` maps figure names (the keys of
    ``report.FILES``) to the relative links they are embedded by. A figure not in
    ``figures`` is left out of its section."""
    parts = [
        _header_section(results),
        _checks_section(results),
        _bounce_section(results.bounce_variability),
        _first_hit_section(results, figures),
        _second_hit_section(results, figures),
        _juggling_section(results, figures),
        _state_model_section(results.state_model),
        _error_maps_section(results, figures),
        _departures_section(),
        _limits_section(results),
        _beyond_section(results, figures),
        _footer_section(),
    ]
    return "\n\n".join(p.strip("\n") for p in parts) + "\n"


def _header_section(results: ProtocolResults) -> str:
    """The title, the conventions of every table, and which world, seed and version ran."""
    return "\n".join([
        "# Task-level learning of juggling: a reproduction of Aboaf, Drucker & Atkeson (1989)",
        "",
        "One run of the paper's protocol by `juggler reproduce`, every table beside the paper's "
        "numbers. Positions in metres, paddle coordinates; the task vector is (x, y, z) = where "
        "the ball lands next on the paddle and how high it rises; error = result − target.",
        "",
        *table(["world", "version", "parameter hash", "seed", "run time", "juggler version",
                "MuJoCo version", "BLAS kernel"],
               [[f"`{results.world}`", str(results.world_version),
                 f"`{results.world_hash[:16]}`", str(results.seed),
                 duration(results.elapsed_s), results.juggler_version,
                 results.software.get("mujoco", "-"),
                 results.software.get("blas_kernel", "-")]]),
    ])


def _checks_section(results: ProtocolResults) -> str:
    """The paper's observations restated as checks on this run, each marked ✓ or ✗."""
    checks = results.checks
    rows = [["✓" if c.passed else "✗", c.name, c.target, c.measured] for c in checks]
    passed = sum(c.passed for c in checks)
    return "\n".join([
        "## Checks", "",
        *table(["", "check", "target", "measured"], rows, align="clll"),
        "", f"**{passed} of {len(checks)} checks passed.** Each target restates a shape the "
        "paper reports (signs, orderings, rough ratios), not its digits. A check is judged on "
        "the point values (the means and their ratios), not on their intervals: a pass or a "
        "fail near its bound is to be read with the interval beside it.",
    ])


def _bounce_section(bounce: BounceVariability) -> str:
    """The drop test: σ of the next landing and of the bounce apex beside the paper's."""
    labels = ("σx, next landing x (m)", "σy, next landing y (m)", "σz, bounce apex z (m)")
    rows = [[label, num(run), num(ref, 2), num(ratio(run, ref), 2)]
            for label, run, ref in zip(labels, bounce.sigma_m, paper.BOUNCE_STD_M, strict=True)]
    return "\n".join([
        "## 1. Bounce variability (drop test)", "",
        f"The ball is dropped from {num(bounce.height_m, 2)} m onto the still, level paddle, "
        f"{bounce.drops} drops (the paper: from {paper.DROP_HEIGHT_M} m); standard deviation "
        "of where it lands next and of how high it bounces"
        + (f", over the {bounce.drops - bounce.lost_drops} drops that came down on the paddle "
           f"({bounce.lost_drops} bounced off it)." if bounce.lost_drops else "."),
        "",
        *table(["quantity", "this run", "paper", "this run / paper"], rows, align="lrrr"),
        "", "Compare each σ with the paper's: they are the noise floor, and one σ is the "
        "threshold below which a learned hit's error counts as converged (the paper's section "
        "3.1).",
    ])


def _first_hit_section(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """Learning the first hit: this run's iterations beside the paper's Figure 2."""
    first = results.first_hit
    iterations = first.iterations
    target = vec(results.target, 2)
    if tuple(results.target) != paper.TARGET:
        target += f"; the paper's {vec(paper.TARGET, 2)}"
    lines = [
        "## 2. Learning the first hit (the paper's Figures 2 and 3)", "",
        f"The ball falls from the solenoid; target {target}: land at the paddle centre after "
        "rising 1.0 m. "
        f"Constant-correction learning (equations 4-6), {_trials_text(iterations)} trials "
        f"averaged per iteration (the paper: {paper.FIRST_HIT_TRIALS}).",
        "",
        *table(
            ["", "this run", "paper"],
            [["iterations", str(len(iterations)), str(len(paper.FIRST_HIT_ROWS))],
             ["error before learning (m)", vec(iterations[0].error),
              vec(paper.FIRST_HIT_ROWS[0].error, 2)],
             ["learned aim (m)", vec(first.learned_aim), vec(paper.FIRST_HIT_LEARNED_AIM, 2)],
             ["converged (every error component < 1σ)", _yes_no(first.converged), "yes"],
             [RHO_ROW, _rho(first.rho), DASH]],
            align="lll",
        ),
        "", "**This run**", "",
        *_iteration_table(iterations, results.sigma_m),
        "",
        f"**The paper, Figure 2** ({paper.FIRST_HIT_TRIALS} trials per iteration; the last "
        "result is restored as target + error)",
        "",
        *table(
            ["iteration", "aim (m)", "result (m)", "error (m)"],
            [[str(i), vec(r.aim, 2), vec(r.result, 2), vec(r.error, 2)]
             for i, r in enumerate(paper.FIRST_HIT_ROWS, start=1)],
            align="rlll",
        ),
        "",
        "Compare the signs of the first error (the paper: −x, +y, +z, to the left, forward "
        "and too high), the number of iterations until every component is within 1σ, and "
        "the learned aim (the paper's aims to the right, backward and low). "
        + _first_error_size(np.asarray(iterations[0].error)),
    ]
    lines += _figure_link(figures, "first_hit_errors",
                          "x, y, z error of the first hit per learning iteration")
    return "\n".join(lines)


def _first_error_size(error: np.ndarray) -> str:
    """How large this run's first error is beside the paper's: a smaller one takes fewer
    iterations to learn away."""
    ours = float(np.linalg.norm(error))
    theirs = float(np.linalg.norm(paper.FIRST_HIT_ROWS[0].error))
    return (f"This run's first error is {ours / theirs:.2f} times the paper's in size "
            f"({ours:.2f} m against {theirs:.2f} m).")


def _second_hit_section(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """Learning the second hit from the first hit's aim: start, iterations and final aim
    beside the paper's section 3.2."""
    second = results.second_hit
    iterations = second.iterations
    lines = [
        "## 3. Learning the second hit (the paper's section 3.2, Figure 4)", "",
        "The ball comes down from the first hit's 1.0 m bounce; same target, learning starts "
        "from the first hit's learned aim. The paper tabulates only the start and final aims "
        f"and the number of iterations; trials per iteration here: {_trials_text(iterations)}"
        f" (the paper: 1 for seven iterations, until one met the criterion, then 3 \"to "
        f"further improve the aim\"). "
        f"{_second_hit_trials_rule(iterations)}",
        "",
        *table(
            ["", "this run", "paper"],
            [["start aim (m)", vec(iterations[0].aim), vec(paper.SECOND_HIT_START_AIM, 2)],
             ["error at the start aim (m), its first trial", vec(iterations[0].error),
              DASH],
             *([] if results.transfer is None else [[
                 f"error at the start aim (m), {results.transfer.trials} trials of their own "
                 "averaged (the non-transfer check's)", vec(results.transfer.error), DASH]]),
             ["iterations", str(len(iterations)), str(paper.SECOND_HIT_ITERATIONS)],
             ["final aim (m)", vec(second.learned_aim), vec(paper.SECOND_HIT_FINAL_AIM, 2)],
             ["converged (every error component < 1σ)", _yes_no(second.converged), "yes"],
             [RHO_ROW, _rho(second.rho), DASH]],
            align="lll",
        ),
        "", "**This run**", "",
        *_iteration_table(iterations, results.sigma_m),
        "",
        "Compare: the first hit's aim should not transfer (an error at the start aim above "
        "1σ and above t SE of its own trials on some axis: the second hit's trials scatter "
        "far more than the drop's σ_z, so against σ alone the second hit's own learned aim "
        "would pass too), and the final aim should "
        "differ from the first hit's learned aim, as the paper's (0.06, −0.12, 0.84) differs "
        "from (0.13, −0.16, 0.67).",
    ]
    lines += _figure_link(figures, "second_hit_errors",
                          "x, y, z error of the second hit per learning iteration")
    return "\n".join(lines)


def _juggling_section(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """Hits per run under the three conditions beside the paper's, the ratios of the means,
    and, when other seeds were run, the same per seed."""
    juggling = results.juggling
    rows = []
    for cond in CONDITIONS:
        ref = paper.JUGGLING[cond]
        stats = juggling.get(cond)
        run_cells = (["not run", DASH, DASH, DASH] if stats is None else
                     [str(stats.runs), run_lengths(stats), str(stats.min), str(stats.max)])
        rows.append([paper.CONDITION_LABELS[cond], *run_cells, integer(ref.runs),
                     ("~" if ref.approximate else "") + num(ref.mean, 0), integer(ref.min),
                     integer(ref.max)])
    ratios = []
    for top, bottom in (("constant", "none"), ("state_based", "constant"),
                        ("state_based", "none")):
        ref = ratio(paper.JUGGLING[top].mean, paper.JUGGLING[bottom].mean)
        # The checks' own text (interval, and a lower bound where the top has capped runs).
        run = (ratio_text(juggling, top, bottom, seed=results.seed)
               if top in juggling and bottom in juggling else DASH)
        ratios.append(f"{paper.CONDITION_LABELS[top]} / {paper.CONDITION_LABELS[bottom]} "
                      f"(paper {num(ref, 1)}×): {run}")
    lines = [
        "## 4. Juggling: consecutive hits per run (the paper's sections 3 and 4)", "",
        "Hits per run until the ball is hit out of reach, under the three conditions: no "
        "learning (aim = target), the learned constant first- and second-hit aims, and the "
        "state-based polynomial correction Δaim(x, y). Hits per run: the mean with its 95 % "
        "confidence interval, the median, and the runs stopped at the cap (their true "
        "lengths are longer, so with capped runs the mean is a lower bound).",
        "",
        *table(["condition", "runs", "hits per run", "min", "max", "paper runs",
                "paper mean", "paper min", "paper max"], rows, align="lrlrrrrrr"),
        "", "Ratios of the mean hits per run: " + "; ".join(ratios) + ".", "",
        "Compare the ordering no learning < constant < state-based and the rough ratios of the "
        "means (the paper: about 2 → 8 → 21), not the digits; a lone run's count is noisy, so "
        "look at the means and the spread.",
        *_overshoot(juggling.get("state_based")),
    ]
    if results.other_seeds:
        lines += _other_seeds(results.summary(), results.other_seeds)
    lines += _figure_link(figures, "hits_per_run", "hits per run for each condition")
    return "\n".join(lines)


def _overshoot(stats: RunLengthStats | None) -> list[str]:
    """Why a state-based mean far above the paper's is no failure of the checks, and what it
    owes to the world: nothing where it is within twice the paper's."""
    reference = paper.JUGGLING["state_based"].mean
    if stats is None or stats.mean <= 2.0 * reference:
        return []
    return ["", f"The state-based mean here, {stats.mean:.2f} hits, is "
            f"{stats.mean / reference:.1f} times the paper's {num(reference, 0)}"
            + (" (a lower bound: capped runs)" if stats.capped_runs else "") + ". The "
            "polynomial is a quadratic in the point of the paddle the ball is hit from: in a "
            "world whose errors over the paddle are mostly such a quadratic (lab1989's bowed "
            "paddle) it corrects more of them than the paper's did (its R², section 5, beside "
            "the paper's), and by default it is fitted without the hits predicted over the "
            "paddle's rim (`--state-fit-hits all` fits every hit, as the paper did). The "
            "checks ask for at least twice the constant correction's mean and 15 hits; they "
            "do not fail on an overshoot."]


def _other_seeds(this_run: SeedSummary, others: Sequence[SeedSummary]) -> list[str]:
    """The protocol again with other seeds: per seed, the first hit before learning, hits per
    run of each condition, the state model's R² and the checks; then the means over seeds."""
    summaries = [(f"{this_run.seed} (this run)", this_run),
                 *((str(s.seed), s) for s in others)]
    rows = []
    for label, s in summaries:
        failed = f" (failed: {'; '.join(s.failed_checks)})" if s.failed_checks else ""
        rows.append([
            label, vec(s.first_hit_error, 2), str(s.first_hit_iterations),
            *(run_lengths(s.juggling[c]) if c in s.juggling else "not run"
              for c in CONDITIONS),
            DASH if s.state_r2 is None else ", ".join(num(v, 2) for v in s.state_r2),
            f"{s.checks_passed} of {s.checks}{failed}",
        ])
    pooled = []
    for cond in CONDITIONS:
        # Every seed juggles as many runs, so the pooled mean is the mean of the seeds'
        # means; pooled, it has its interval and capped runs like every other cell, and
        # beside it the interval over seeds: one seed's runs share its learned aims and
        # fit, so the runs' interval is too narrow for the protocol itself.
        stats = [s.juggling[cond] for _, s in summaries if cond in s.juggling]
        if not stats:
            pooled.append(DASH)
            continue
        all_seeds = pooled_run_length_stats([st.hits for st in stats],
                                            max_hits=stats[0].max_hits, seed=this_run.seed)
        pooled.append(f"{run_lengths(all_seeds)}; over seeds "
                      f"{session_interval_text(all_seeds)}")
    rows.append(["**all seeds' runs** (95 % CI of the runs; over seeds: of the seeds' "
                 "means, Student's t)", "", "", *pooled, "", ""])
    return ["", "### The same protocol with other seeds", "",
            *table(["seed", "first-hit error before learning", "first-hit iterations",
                    *(f"{paper.CONDITION_LABELS[c]}: hits per run" for c in CONDITIONS),
                    "R² x, y, z", "checks passed"], rows, align="llrlllll"),
            "", "Compare: the ordering of the three conditions should hold for every seed, not "
            "only for the seed reported above."]


def _state_model_section(model: StateModel | None) -> str:
    """The fitted polynomial Δaim(x, y): coefficients and R² per component beside the
    paper's (the paper's rows are shown also when the model was not fitted)."""
    terms = paper.STATE_MODEL_TERMS
    lines = ["## 5. The state-based correction Δaim(x, y) (the paper's section 4)", "",
             "Δaim_c(x, y) = b₀ + b_x·x + b_y·y + b_xy·xy + b_x²·x² + b_y²·y², fitted by "
             "least squares per component c to the correction each hit of the "
             "constant-correction runs needed, result − aim (equation 6 per state: the "
             "learned second-hit correction plus the error that remained, so the intercepts "
             "include that correction), (x, y) the point on the paddle the ball is hit from "
             "(m).", ""]
    if model is None:
        lines += ["The state-based model was not fitted in this run.", ""]
    else:
        n_rim = model.rim_hits_excluded
        rim = (f"; {n_rim} {'hit' if n_rim == 1 else 'hits'} predicted over the paddle's rim "
               f"{'was' if n_rim == 1 else 'were'} left out, the flat-paddle models do not "
               "cover them (`--state-fit-hits all` fits every hit, as the paper's text reads)"
               if n_rim else "")
        if model.fitted_hits == "all":
            rim = "; every measured hit, those predicted over the paddle's rim too"
        lines += [f"Fitted to {model.n_samples} hits (the paper: "
                  f"{paper.STATE_MODEL_SAMPLES}): each constant-correction run's hits from its "
                  f"second on, its first hit having an aim of its own (section 2 above){rim}.", ""]
    rows = []
    for c in COMPONENTS:
        if model is not None:
            # Columns follow the paper's term order, whatever order the fit keeps them in.
            by_term = dict(zip(model.terms, model.coefficients[c], strict=True))
            rows.append([f"Δaim_{c}", "this run", *(num(by_term.get(t)) for t in terms),
                         num(model.r2[c], 2)])
        rows.append([f"Δaim_{c}", "paper", *(num(v) for v in paper.STATE_MODEL_COEFFICIENTS[c]),
                     num(paper.STATE_MODEL_R2[c], 2)])
    lines += table(["component", "source", *(_TERM_LABELS[t] for t in terms), "R²"], rows,
                   align="ll" + "r" * (len(terms) + 1))
    lines += ["", "Compare the R² per component (the paper: x 0.24 < y 0.60 < z 0.76, where the "
              "ball is hit from predicts the x error least) and the constant terms; the other "
              "coefficients reflect this world's model errors and need not match in digits."]
    return "\n".join(lines)


def _error_maps_section(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """Figure 5 in numbers: per component, the count-weighted mean |cell error| and the range
    of the cell means over the paddle, before and after learning."""
    maps = results.error_maps
    lines = ["## 6. Errors over the paddle before and after learning (the paper's Figure 5)", ""]
    if maps.before is None and maps.after is None:
        lines.append("The error maps were not measured in this run.")
        return "\n".join(lines)
    edges = np.asarray(maps.edges_m)
    n = len(edges) - 1
    lines += [f"Mean error of the hits from each of {n} × {n} cells of "
              f"{num(float(np.mean(np.diff(edges))), 3)} m over the paddle (as the paper's 16 "
              f"cells of {paper.ERROR_MAP_CELL_M} m), before learning (constant correction) and "
              "after (state-based). Below, the mean |cell error| over every cell, weighted by "
              "its hits, and the range of the cell means (max − min) over the cells of at least "
              f"{RANGE_CELL_HITS} hits only (the mean of one or two hits is as noisy as a "
              "bounce).", ""]
    rows = []
    for k, c in enumerate(COMPONENTS):
        cells = [num(v) for phase in (maps.before, maps.after) for v in _map_summary(phase, k)]
        rows.append([c, *cells, paper.ERROR_MAP_NOTES[c]])
    counts = [DASH if m is None else str(int(m.count.sum())) for m in (maps.before, maps.after)]
    rows.append(["hits mapped", counts[0], "", counts[1], "",
                 f"{paper.STATE_MODEL_SAMPLES} hits before learning"])
    lines += table(["component", "before: mean abs (m)", "before: range (m)",
                    "after: mean abs (m)", "after: range (m)", "the paper's reading"],
                   rows, align="lrrrrl")
    lines += ["", "Compare: before learning the errors should depend on where the ball is hit "
              "(a large range); after learning they should be smaller and more uniform (the "
              f"paper: {paper.ERROR_MAP_NOTES['after']}). Grey cells in the figure are empty. "
              "The errors are signed, in the paddle coordinates of every table, which the "
              "paper's words read alike: −x is to the left and +y forward (its first hit's "
              "error (−0.26, +0.46) is 'forward, to the left', its Figure 5's negative x "
              "error 'to the left')."]
    lines += _figure_link(figures, "error_maps",
                          "x, y, z error per paddle cell before and after learning")
    return "\n".join(lines)


DEPARTURES = (
    "**The bounce variability σ**, the learning stages' stopping rule, is measured from "
    "ground truth, the paddle levelled by hand as an experimenter would (the paper does not "
    "say how it measured it); the learners never see it.",
    "**The state-based fit** leaves out the hits predicted over the paddle's rim by default "
    "(`--state-fit-hits all` fits every hit, as the paper did), and takes each run's hits "
    "from its second on, the first having an aim of its own.",
    "**The second hit** goes from single trials to averages of 3 once a single trial meets "
    "the criterion, as the paper's did after seven, and also after 8 single trials that did "
    "not, which the paper does not say (section 3 above).",
    "**The feed-forward torque** adds the pitch joint's nominal gravity torque to the "
    "paper's inertia times acceleration.",
    "**The swing** passes through the contact at a constant joint velocity between its two "
    "quintic phases (the paper: fifth-order polynomials), so that the hitting state holds "
    "over the whole contact.",
    "**The contact point** is found again on the paddle in its hitting pose (tilted and "
    "raised, it meets the ball a little before the z = 0 plane), and the landing plane of "
    "the ballistic fits is the ball centre's, one radius above the paddle's surface.",
    "**The non-transfer check** tries the first hit's learned aim on the second hit in 10 "
    "trials of their own, averaged, beside the second hit's learning (the paper reports its "
    "first, single, trial), and counts an error only where it stands out of the trials' own "
    "noise (t SE); they are `transfer` in `results.json` (with `error_se`) and `hits.csv`.",
    "**The impact speeds**: the paper's 1.5 and 1.0 m/s do not match its drop heights; the "
    "physics gives about 5.4 and 4.4 m/s.",
)
"""What this replica does otherwise than the paper says, each where the paper is silent or
its numbers disagree with themselves; the modules' docstrings have the details."""


def _departures_section() -> str:
    """What this replica does otherwise than the paper (DEPARTURES)."""
    return "\n".join(["## Departures from the paper", "",
                      *(f"- {item}" for item in DEPARTURES)])


def _limits_section(results: ProtocolResults) -> str:
    """The paper's closing question, and the commands that answer it for this world (they
    take minutes, more than the protocol itself, so the report points to them)."""
    world = results.world
    return "\n".join([
        "## What limits performance", "",
        "The paper ends: \"It is not yet clear what limits the current performance of the "
        "robot juggling system.\" Two commands answer it for this world:", "",
        f"- `juggler floor --world {world}`: the noise floor, the run length a robot with "
        "perfect models would reach in this world's noise alone (its noise-only twin). Not a "
        "bound where the world's ball, air or paddle contact make the ball easier to keep up "
        "than the ideal world's (lab1989's do): `juggler floor --twin physical` keeps them;",
        f"- `juggler budget --world {world}`: each imperfection alone on that twin, ranked by "
        "the share of the gap to the floor it explains, with its first-hit error.",
    ])


def _beyond_section(results: ProtocolResults, figures: Mapping[str, str]) -> str:
    """This project's learners against the paper's polynomial and the noise floor: measured
    here with ``--beyond``, otherwise the commands that measure them."""
    world = results.world
    commands = [
        f"- `juggler compare --learners polynomial,newton,lwr,rls,gp --worlds {world} "
        "--seeds 0-9 --practice-hits 105 --max-hits 1000`: mean hits with 95 % intervals "
        "beside the noise floor, over ten seeds;",
        f"- `juggler curve --learners polynomial,lwr,rls,gp --world {world}`: mean hits "
        "against practice hits;",
        f"- `juggler reproduce --world {world} --first-hit-learner newton`: this protocol with "
        "the first- and second-hit stages learned by the Newton correction.",
    ]
    lines = ["## Beyond the paper", ""]
    beyond = results.beyond
    if beyond is None:
        return "\n".join([
            *lines, "Learners the paper did not have (`juggler learners`: Newton, locally "
            "weighted regression, recursive least squares, Gaussian processes, the sweet "
            "spot's landing shift on any of them) against its "
            "polynomial and the noise floor, and how fast each learns. `juggler reproduce "
            "--beyond` measures them on this world and seed (minutes more); for more seeds:",
            "", *commands])
    from juggler.experiments.beyond import FOLDER, HALF_BUDGET, PAPER_BUDGET

    budgets = beyond.curves.settings["budgets"]
    floor = beyond.floor
    rows = [[name, *[_short_run_lengths(beyond.point(name, b)) for b in budgets]]
            for name in beyond.learners]
    rows.append(["noise floor (no learning, the world's noise only)",
                 *[_short_run_lengths(floor)] * len(budgets)])
    settings = beyond.curves.settings
    lines += [
        f"Each learner practised once on seed {results.seed} and, after each number of its "
        f"practice hits, juggled {settings['runs']} runs with learning frozen (capped at "
        f"{settings['max_hits']} hits), the same runs for every learner and for the noise "
        "floor (`juggler floor`). Mean hits per run with the 95 % interval and the capped "
        "runs (a mean with capped runs is a lower bound). The paper's protocol learns from "
        f"about {PAPER_BUDGET} hits (≈ 50 learning trials and ≈ 160 practice hits).", "",
        *table(["learner", *[f"after {b} practice hits" for b in budgets]], rows,
               align="l" + "r" * len(budgets)),
    ]
    readings = []
    best = beyond.best_at(HALF_BUDGET) if HALF_BUDGET in budgets else None
    if best is not None and PAPER_BUDGET in budgets and "polynomial" in beyond.learners:
        half, poly = beyond.point(best, HALF_BUDGET), beyond.point("polynomial", PAPER_BUDGET)
        readings.append(
            f"- Half the practice: {best}, the best after {HALF_BUDGET} hits, "
            f"{run_lengths(half)}, against the polynomial's {run_lengths(poly)} after "
            f"{PAPER_BUDGET} ({num(ratio(half.mean, poly.mean), 2)}×"
            f"{_paired_ratio_text(half, poly, seed=results.seed)}; picked as the best of "
            f"{len(beyond.learners) - 1} on these same runs, which favours it: the ratio is "
            "biased up).")
    if PAPER_BUDGET in budgets and floor.mean > 0:
        shares = ", ".join(_floor_share(name, beyond.point(name, PAPER_BUDGET), floor,
                                        seed=results.seed)
                           for name in beyond.learners)
        readings.append(f"- Share of the noise floor's mean after {PAPER_BUDGET} hits, with "
                        "its 95 % interval (the runs paired: the learner's and the floor's "
                        "run k start from one seed; with capped runs on either side a share "
                        f"is no bound): {shares}.")
    if beyond.skipped:
        readings.append("- Left out: " + "; ".join(f"{name} ({why})" for name, why
                                                    in beyond.skipped.items()) + ".")
    if readings:
        lines += ["", *readings]
    lines += ["", f"One seed makes wide intervals. The files (curve.json, the practice "
              f"stores) are in `{FOLDER}/`; for more seeds:", "",
              *commands]
    lines += _figure_link(figures, "beyond_learning_curve",
                          "mean hits against practice hits, one curve per learner")
    return "\n".join(lines)


def _floor_share(name: str, point: RunLengthStats, floor: RunLengthStats, *,
                 seed: int) -> str:
    """``gp 113 % (95 % CI 80-150)``: a learner's mean over the noise floor's, on the same
    evaluation runs, with the paired bootstrap's interval."""
    return (f"{name} {100 * point.mean / floor.mean:.0f} %"
            + _paired_ratio_text(point, floor, seed=seed, scale=100.0, digits=0))


def _paired_ratio_text(top: RunLengthStats, bottom: RunLengthStats, *, seed: int,
                       scale: float = 1.0, digits: int = 2) -> str:
    """`` (95 % CI 1.10-1.40)``, the paired bootstrap's interval of ``mean(top) /
    mean(bottom)`` over runs that pair up (the same evaluation runs), times ``scale`` (100:
    in per cent), or why there is none."""
    from juggler.experiments.results import no_resampled_interval_text, paired_ratio_interval

    interval = paired_ratio_interval(top.hits, bottom.hits, seed=seed)
    missing = no_resampled_interval_text(interval, min(top.runs, bottom.runs))
    return missing if missing is not None else (
        f" (95 % CI {scale * interval[0]:.{digits}f}-{scale * interval[1]:.{digits}f})")


def _short_run_lengths(stats: RunLengthStats) -> str:
    """A table cell: ``mean (low-high), k capped``."""
    ci = interval_text(stats.ci95, stats.runs, digits=1)  # the mean's precision
    return f"{stats.mean:.1f}{ci}, {stats.capped_runs} of {stats.runs} capped"


def _footer_section() -> str:
    """Where the paper's numbers and this run's machine-readable results are."""
    return ("---\n\nThe paper's numbers are kept in `juggler.experiments.paper`; this run's "
            "machine-readable results are in [results.json](results.json) and every hit is a "
            "line of [hits.csv](hits.csv).")


def _iteration_table(iterations: Sequence[LearningIteration], sigma: np.ndarray) -> list[str]:
    """One row per learning iteration, marking the error components outside this run's 1σ."""
    rows = [[str(i), str(it.trials), vec(it.aim), vec(it.result), vec(it.error),
             _within(it.error, sigma)] for i, it in enumerate(iterations, start=1)]
    sig = ", ".join(f"σ{c} = {num(s)}" for c, s in zip(COMPONENTS, sigma, strict=True))
    return [*table(["iteration", "trials", "aim (m)", "result (m)", "error (m)", "within 1σ"],
                   rows, align="rrllll"),
            "", f"1σ is this run's bounce variability ({sig} m); "
            "\"no (…)\" names the components outside it."]


def _within(error: Sequence[float], sigma: np.ndarray) -> str:
    outside = [c for c, e, s in zip(COMPONENTS, error, sigma, strict=True) if abs(e) >= s]
    return "yes" if not outside else f"no ({', '.join(outside)})"


def _second_hit_trials_rule(iterations: Sequence[LearningIteration]) -> str:
    """How this run chose the second hit's trials per iteration (``ProtocolConfig``): single
    trials until one meets the criterion or for at most ``second_hit_single_max_iterations``,
    then ``second_hit_averaged_trials`` averaged."""
    trials = [it.trials for it in iterations]
    single = next((k for k, t in enumerate(trials) if t != 1), len(trials))
    if single == len(trials):
        return "Here every iteration had a single trial."
    return (f"Here a single trial each for the first {single}, then {trials[single]} "
            "averaged: a single trial is as noisy as the bounce itself, so the averaging "
            "starts once a single trial meets the criterion or after at most "
            f"a number of single trials ({SECOND_HIT_SINGLE_MAX_ITERATIONS} by default).")


def _trials_text(iterations: Sequence[LearningIteration]) -> str:
    """The trials per iteration: one number if they are all the same, else the list."""
    trials = list(dict.fromkeys(str(it.trials) for it in iterations))
    return trials[0] if len(trials) == 1 else ", ".join(str(it.trials) for it in iterations)


RHO_ROW = "ρ(I − J G) of its update, J from its trials"
"""The stage tables' row of :attr:`LearningStage.rho`."""


def _rho(rho: float | None) -> str:
    """A stage's ρ(I - J G): below 1 the error shrinks by that factor an iteration."""
    if rho is None:
        return DASH + (" (its trials do not determine J: their aims varied in too few "
                       "directions, or no trial met the face)")
    return convergence_text(rho)


def _yes_no(flag: bool) -> str:
    return "yes" if flag else "no"


RANGE_CELL_HITS = 5
"""The fewest hits of a cell whose mean counts in the error maps' range: with every cell, the
range after learning grew (x 0.077 m to 0.133 m on seed 0) only through cells of one hit."""


def _map_summary(phase: ErrorMap | None, k: int) -> tuple[float | None, float | None]:
    """Count-weighted mean |cell mean| (every cell) and range (max − min) of the cell means of
    the cells of at least RANGE_CELL_HITS hits, of component ``k`` (m); None for a phase not
    mapped, a component with no finite cell, or (the range) no cell with enough hits."""
    if phase is None:
        return None, None
    grid = phase.mean[..., k]
    ok = np.isfinite(grid)
    if not ok.any():
        return None, None
    values = grid[ok]
    counted = grid[ok & (phase.count >= RANGE_CELL_HITS)]
    spread = float(counted.max() - counted.min()) if counted.size else None
    return float(np.average(np.abs(values), weights=phase.count[ok])), spread


def _figure_link(figures: Mapping[str, str], name: str, alt: str) -> list[str]:
    return [] if name not in figures else ["", f"![{alt}]({figures[name]})"]
