"""The ``juggler`` command line: one sub-command per experiment, each with ``--json``.

Bad input (an unknown world, a wrong key or value in a world file, an impossible option)
prints one line, ``juggler: error: ...``, and exits with status 2.
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from juggler import choose_headless_gl
from juggler.progress import LoggedProgress
from juggler.world.params import (
    DEFAULT_WORLD,
    WorldParameterError,
    WorldParams,
    apply_settings,
    describe_parameters,
    load_world,
)

console = Console(stderr=True)

NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())
"""click >= 8.2 raises this for a bare ``juggler`` (8.1 prints the help itself)."""

MAX_RUNS = 1_000_000  # practice.MAX_DEFAULT_RUNS, the default --max-runs, is at most this
"""The most runs, drops or seeds one command takes: each has a seed made up front (a few
hundred bytes), and a typo such as 10**12 should be refused, not fill the memory."""
MAX_HITS = 1_000_000_000
"""The most hits any hit count or cap takes (``--hits``, ``--max-hits``, ``--practice-hits``,
``--budgets``): at ~25 ms of CPU a hit, a billion is most of a CPU-year, more than any run
means; a typo such as 10**20 is refused instead of running until killed."""




class InputError(ValueError):
    """A problem with what the user asked for (reported in one line, exit status 2)."""


class WholeNumber(click.IntRange):
    """click's bounded integer, named as one: ``'2.5' is not a valid integer``, where click's
    own says "not a valid integer range" (a count is no range) and shows INTEGER RANGE."""

    name = "integer"


def _fail(message: str) -> None:
    click.echo(f"juggler: error: {message}", err=True)
    sys.exit(2)


def friendly_errors(fn: Callable) -> Callable:
    """Turn the project's input errors (bad options, world files, stores, learners) into one
    line and exit status 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from juggler.experiments.outputs import OutputFolderError
        from juggler.experiments.parallel import ClusterError, WorkerMismatchError
        from juggler.experiments.protocol import ProtocolError
        from juggler.experiments.store import StoreError
        from juggler.learning.base import ContractError, TooFewRecordsError
        from juggler.learning.registry import LearnerSpecError
        from juggler.world.camera import ForkedOpenGLError, OpenGLUnavailableError

        try:
            return fn(*args, **kwargs)
        except ClusterError as exc:  # mid-run too: then say what was kept, as Ctrl-C does
            # Not "go on with the same command" where that must fail the same way.
            said = None if isinstance(exc, WorkerMismatchError) else _interrupt_hint_text()
            _fail(f"{exc}; {said}" if said else str(exc))
        except (WorldParameterError, InputError, ProtocolError, TooFewRecordsError,
                ContractError, StoreError, LearnerSpecError, OpenGLUnavailableError,
                ForkedOpenGLError, OutputFolderError) as exc:
            _fail(str(exc))
        except Exception as exc:
            from juggler.learning.registry import learner_fault

            fault = learner_fault(exc)
            if fault is None or os.environ.get("JUGGLER_TRACEBACK"):
                raise  # juggler's own bug, or the whole traceback asked for
            # The user's learner failed: its frames, not juggler's, are what to debug.
            message = (f"juggler: error: {fault}\n(JUGGLER_TRACEBACK=1 shows the whole "
                       "traceback.)")
            kept = _fault_hint() if callable(_fault_hint) else None
            click.echo(message + (f"\n{kept}" if kept else ""), err=True)
            sys.exit(1)

    return wrapper


def progress_bar(description: str, total: int) -> LoggedProgress:
    """A live bar titled ``description`` on a terminal, plain lines in a log; on stderr, so
    that stdout carries a command's table or ``--json`` object alone (a log of
    ``juggler compare --json > r.json 2> log`` says how far the sweep is). The caller adds the
    task, whose description is the unit counted."""
    return LoggedProgress(TextColumn(description), BarColumn(), MofNCompleteColumn(),
                          TimeElapsedColumn(), console=console, title=description,
                          transient=True)


def emit_json(obj: Any) -> None:
    click.echo(json.dumps(obj, indent=2))


world_option = click.option(
    "--world", "world", default=DEFAULT_WORLD, show_default=True,
    help="Built-in world (ideal, lab1989, workshop) or a TOML world file (its base = NAME; "
         "without one it starts from ideal).")
def _settings_have_values(ctx: click.Context, param: click.Parameter,
                          settings: tuple[str, ...]) -> tuple[str, ...]:
    """``--set cameras.latency_s 0.03`` (a space for the '='): named here, before click
    reports the value as an "unexpected extra argument"."""
    for setting in settings:
        if "=" not in setting:
            raise click.BadParameter(f"{setting!r} has no value: write SECTION.KEY=VALUE, "
                                     f"e.g. --set {setting}=... (with '=', no spaces)")
    return settings


set_option = click.option(
    "--set", "settings", multiple=True, metavar="SECTION.KEY=VALUE",
    callback=_settings_have_values,
    help="Change one world parameter for this run, e.g. --set cameras.latency_s=0.02 "
         "(repeatable; juggler params lists the keys).")
seed_option = click.option("--seed", type=WholeNumber(min=0), default=0, show_default=True,
                           help="Seed of every random draw of the run.")
json_option = click.option("--json", "as_json", is_flag=True,
                           help="Print one JSON object instead of a table.")
jobs_option = click.option(
    "--jobs", type=WholeNumber(min=1), default=None,
    help="Runs in parallel on this many processes [default: every core]; the numbers are "
         "the same for any --jobs.")
scheduler_option = click.option(
    "--scheduler", default=None, metavar="ADDRESS",
    help="Send the runs to this Dask scheduler (tcp://host:8786) instead; needs "
         "juggler[dask]. Same numbers as a local run.")


GOAL_NOT_REACHED = 1
"""Exit status of ``practice`` and ``soak`` when ``--max-runs`` stopped them short of their goal
(after their output, which says so): a script can tell it from a goal reached (0) and from an
error (2)."""
JOBS_PER_CORE = 4
"""``--jobs`` above this many processes a core (or 8 on a small machine) is refused: the runs
are CPU-bound, so more processes than cores only share them, each holding its own MuJoCo
model, and a typo (``--jobs 99999``) started dozens of workers on 2 cores."""


def _executor(jobs: int | None, scheduler: str | None):
    from juggler.experiments.parallel import Executor, cpu_count

    most = max(8, JOBS_PER_CORE * cpu_count())
    if jobs is not None and jobs > most:
        raise InputError(f"--jobs {jobs}: this process may use {cpu_count()} cores, and runs "
                         "on more processes than cores only share them (no faster); at most "
                         f"{most} are allowed (the default, one a core, is {cpu_count()}), or "
                         "use --scheduler for a cluster")
    if scheduler is not None and jobs is not None:
        raise InputError("--jobs and --scheduler exclude each other: the cluster has its own "
                         "workers")
    if scheduler is not None:
        try:
            from distributed.comm.addressing import get_address_host_port
        except ImportError:
            raise InputError("--scheduler needs dask.distributed: pip install "
                             "'juggler[dask]'") from None
        try:
            _, port = get_address_host_port(scheduler)
            if not 0 < int(port) < 65536:
                raise ValueError(f"port {port} is not in 1-65535")
        except ValueError as exc:
            raise InputError(f"--scheduler {scheduler!r}: not a Dask scheduler address "
                             f"({exc}); expected e.g. tcp://host:8786") from None
    executor = Executor(jobs=jobs, scheduler=scheduler)
    executor.check_reachable()  # before any output folder is made or any run starts
    return executor


def _world(world: str, settings: tuple[str, ...]) -> WorldParams:
    """The world to run: a built-in name or a TOML file, then the ``--set`` changes."""
    return apply_settings(load_world(world), settings)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is, as Ctrl-C is: joblib then stops its workers
    (killed at once by SIGTERM, the command left them practising, orphaned)."""


def _terminate(signum: int, frame: Any) -> None:
    raise Terminated


_interrupt_hint: str | Callable[[], str] | None = None
"""What the command interrupted now has kept, and how to go on (``on_interrupt``)."""


_SWEEP_HINT = ("every session's practice so far is in {out}/stores; go on with the same "
               "command (the same --out)")
_CLUSTER_HINT = ("; the cluster's workers finish the sessions they had started first (Dask "
                 "cannot stop a running task): until then a rerun finds their stores in use")


def _sweep_hint(out_dir: str, scheduler: str | None) -> str:
    """What a sweep has kept when interrupted, and how to go on; on a cluster, that the
    workers finish their running sessions first."""
    return _SWEEP_HINT.format(out=out_dir) + (_CLUSTER_HINT if scheduler else "")


def _interrupt_hint_text() -> str | None:
    """What the command has kept so far, and how to go on (``on_interrupt``), if it said."""
    return _interrupt_hint() if callable(_interrupt_hint) else _interrupt_hint


_fault_hint: Callable[[], str | None] | None = None
"""What a command has kept when the user's learner fails, asked then (``on_learner_fault``)."""


def on_learner_fault(hint: Callable[[], str | None]) -> None:
    """Say what ``hint()`` returns (if anything) after the report of a failing user learner."""
    global _fault_hint
    _fault_hint = hint


def on_interrupt(hint: str | Callable[[], str]) -> None:
    """Say ``hint`` (or what it returns, asked then) if the command is interrupted (Ctrl-C,
    SIGTERM) from now on."""
    global _interrupt_hint
    _interrupt_hint = hint


class OptionsOnce(click.Command):
    """A sub-command whose options may each be given once, unless made to repeat (``--set``,
    ``--param``): click keeps the last of ``--seed 1 --seed 2`` silently, and a sweep run with
    an option given twice (a pasted command, a script's default and the user's value) would
    run with one of them unsaid. Refused by name, before any work."""

    def make_parser(self, ctx: click.Context) -> Any:
        parser = super().make_parser(ctx)
        parse = parser.parse_args

        def parse_once(args: list[str]) -> Any:
            opts, rest, order = parse(args=args)
            seen: set[str] = set()
            for param in order:
                if (not isinstance(param, click.Option) or param.multiple or param.count
                        or param.is_eager):
                    continue
                if param.name in seen:
                    names = "/".join(param.opts + param.secondary_opts)
                    raise click.UsageError(f"option {names} is given more than once: give it "
                                           "once", ctx=ctx)
                seen.add(param.name)
            return opts, rest, order

        parser.parse_args = parse_once
        return parser


class OneLineErrors(click.Group):
    """Click's usage errors (a value out of range, a missing option) in the project's one-line
    form, ``juggler: error: ...``, exit status 2, instead of usage text; Ctrl-C and SIGTERM
    in one line too, saying what was kept and how to go on. Each sub-command's options are
    given once (:class:`OptionsOnce`)."""

    command_class = OptionsOnce

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            # As click.Abort, which click passes on as it is: a KeyboardInterrupt it first
            # answers with an empty line on stderr, before the command's one line.
            raise click.Abort() from exc

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        global _interrupt_hint, _fault_hint
        _interrupt_hint = _fault_hint = None
        try:
            previous = signal.signal(signal.SIGTERM, _terminate)
        except ValueError:  # not the main thread: leave SIGTERM as it is
            previous = None
        try:
            return self._main(*args, **kwargs)
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)

    def _main(self, *args: Any, **kwargs: Any) -> Any:
        try:
            return super().main(*args, **kwargs)
        except NO_ARGS_IS_HELP as exc:  # bare `juggler`: the help, not an error
            click.echo(exc.ctx.get_help() if exc.ctx else exc.format_message())
            sys.exit(0)
        except click.UsageError as exc:
            _fail(exc.format_message())
        except click.Abort as exc:  # click's form of KeyboardInterrupt (and of EOF)
            terminated = isinstance(exc.__context__, Terminated)
            what = "terminated (SIGTERM)" if terminated else "interrupted"
            said = _interrupt_hint_text()
            hint = f": {said}" if said else ""
            click.echo(f"juggler: {what}{hint}", err=True)
            sys.exit(128 + (signal.SIGTERM if terminated else signal.SIGINT))
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except RuntimeError as exc:
            if "environment variable MUJOCO_GL" not in str(exc):
                raise
            # MuJoCo checks the variable when it is first imported, inside any command.
            _fail(f"{exc} (set MUJOCO_GL=egl or osmesa, or unset it)")


@click.group(cls=OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="juggler")
def main() -> None:
    """Juggler: the 1989 juggling robot of Aboaf, Drucker & Atkeson in MuJoCo."""
    from juggler.experiments.parallel import one_blas_thread

    one_blas_thread()


@main.command(short_help="Drop test: the bounce's spread, from ground truth.")
@world_option
@set_option
# --height's range is release.height_m's (tests/test_cli_params_bench.py checks it).
@click.option("--height", type=click.FloatRange(min=0.2, max=3.0), default=None,
              help="Release height of the ball centre above the paddle (m) [default: the "
                   "world's release.height_m].")
@click.option("--drops", type=WholeNumber(min=2, max=MAX_RUNS), default=200, show_default=True,
              help="Drops onto the still paddle (each its own seed).")
@seed_option
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def drop(world: str, settings: tuple[str, ...], height: float | None, drops: int, seed: int,
         jobs: int | None, scheduler: str | None, as_json: bool) -> None:
    """Drop the ball onto the still paddle: the paper's bounce variability."""
    from juggler.experiments.drop import drop_test

    if height is not None:
        if not math.isfinite(height):
            raise InputError(f"--height {height!r}: expected a finite number of metres")
        if any(s.partition("=")[0].strip() == "release.height_m" for s in settings):
            raise InputError("--height and --set release.height_m exclude each other")
        # As a setting, so that the world's name and hash both say which height was run.
        settings = (*settings, f"release.height_m={height!r}")
    params = _world(world, settings)
    with progress_bar("dropping", drops) as bar:
        task = bar.add_task("drops", total=drops)
        result = drop_test(params, drops=drops, seed=seed,
                           progress=lambda n: bar.update(task, completed=n),
                           executor=_executor(jobs, scheduler))
    summary = result.summary()
    lost = summary["lost_drops"]
    if drops - lost < 2:  # in either output: a spread needs two drops
        raise InputError(f"drop test: {lost} of {drops} drops bounced off the paddle in "
                         f"{summary['world']}: fewer than 2 came down, no bounce variability "
                         "to report")
    if as_json:
        emit_json(summary)
        return
    table = Table(title=f"Drop test: {summary['world']}, {drops} drops from "
                        f"{summary['height_m']} m, seed {seed}"
                        + (f"; {lost} bounced off the paddle (left out)" if lost else ""))
    from juggler.experiments import paper

    table.add_column("quantity")
    table.add_column("measured", justify="right")
    # The paper's spread is of drops from its own height: beside another height, say so.
    same_height = math.isclose(summary["height_m"], paper.DROP_HEIGHT_M)
    table.add_column("paper" if same_height else f"paper (from {paper.DROP_HEIGHT_M:g} m)",
                     justify="right")
    sx, sy = summary["landing_std_m"]
    paper_x, paper_y, paper_z = (f"{v:g}" for v in paper.BOUNCE_STD_M)
    table.add_row("std of next landing x (m)", f"{sx:.4f}", paper_x)
    table.add_row("std of next landing y (m)", f"{sy:.4f}", paper_y)
    table.add_row("std of bounce apex z (m)", f"{summary['apex_std_m']:.4f}", paper_z)
    table.add_row("mean bounce apex (m)", f"{summary['apex_mean_m']:.4f}", "")
    table.add_row("restitution mean", f"{summary['restitution_mean']:.4f}", "")
    table.add_row("restitution std", f"{summary['restitution_std']:.4f}", "")
    Console().print(table)


def _writable_folder(path: str, option: str, files: Iterable[str] = (),
                     folders: Iterable[str] = ()) -> None:
    """Make the output folder now and check that a file can be written in it, and that
    nothing there is in the way of the command's ``files`` and ``folders``, so that a bad
    ``--out`` fails before the run, not after."""
    from pathlib import Path

    from juggler.experiments.outputs import OutputFolderError, check_output_folder

    if not path.strip():
        raise InputError(f"{option} {path!r}: expected a folder name")
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".juggler-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot write there ({exc.strerror or exc})") from None
    try:
        check_output_folder(folder, files, folders)
    except OutputFolderError as exc:
        raise InputError(f"{option} {path}: {exc}") from None


def _seed_list(text: str, seed: int) -> list[int]:
    """``"1,2,3"`` or ``"1-29"`` (as :func:`seed_range`) -> the seeds; empty -> []; a
    one-line error for anything else, a repeated seed or the main seed."""
    if not text.strip():
        return []
    seeds = seed_range(text, "--other-seeds")
    if seed in seeds:
        raise InputError(f"--other-seeds {text!r}: not the main --seed {seed}")
    return seeds


@main.command(short_help="The paper's whole protocol: report, figures, JSON.")
@world_option
@set_option
@seed_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="juggler-out",
              show_default=True, help="Folder for report.md, figures, results.json, hits.csv.")
@click.option("--drops", type=WholeNumber(min=2, max=MAX_RUNS), default=200, show_default=True,
              help="Drops of the bounce-variability test.")
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=20, show_default=True,
              help="Juggling runs per condition.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=100,
              show_default=True, help="End a juggling run after this many hits.")
@click.option("--other-seeds", "other_seeds", default="", metavar="SEEDS",
              help="Also run the whole protocol with these seeds (e.g. 1-4 or 1,3,7) and "
                   "tabulate their juggling "
                   "means and checks beside this run's (each about as long as the main seed's "
                   "run, one per worker).")
@click.option("--first-hit-learner", "first_hit_learner",
              type=click.Choice(["constant", "newton"]), default="constant", show_default=True,
              help="Learner of the first- and second-hit stages: the paper's constant "
                   "correction (equations 4-6) or the Newton correction (its Jacobian from "
                   "the robot's model chain, with the ball's restitution identified from the "
                   "stage's own trials).")
@click.option("--state-fit-hits", "state_fit_hits", type=click.Choice(["face", "all"]),
              default="face", show_default=True,
              help="The practice hits the state-based polynomial is fitted to: those with the "
                   "ball wholly on the paddle's face (as lab1989 was calibrated), or every "
                   "measured hit, rim hits too (the paper's text read literally).")
@click.option("--beyond", is_flag=True,
              help="Also practise and evaluate the learners beyond the paper (newton, lwr, "
                   "rls, gp, sweetspot) beside the polynomial and the noise floor on this "
                   "world and seed, and add the table and the learning curves to the report "
                   "(minutes more).")
@click.option("--beyond-runs", "beyond_runs", type=WholeNumber(min=1, max=MAX_RUNS), default=5,
              show_default=True, help="With --beyond: evaluation runs per learner and budget.")
@click.option("--beyond-max-hits", "beyond_max_hits", type=WholeNumber(min=1, max=MAX_HITS),
              default=500,
              show_default=True, help="With --beyond: the cap of an evaluation run.")
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def reproduce(world: str, settings: tuple[str, ...], seed: int, out_dir: str, drops: int,
              runs: int, max_hits: int, other_seeds: str, first_hit_learner: str,
              state_fit_hits: str, beyond: bool, beyond_runs: int, beyond_max_hits: int,
              jobs: int | None, scheduler: str | None, as_json: bool) -> None:
    """Run the paper's whole protocol and write the report (the main job)."""
    import dataclasses

    ctx = click.get_current_context()
    for name, option in (("beyond_runs", "--beyond-runs"), ("beyond_max_hits",
                                                             "--beyond-max-hits")):
        if not beyond and ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT:
            raise InputError(f"{option} needs --beyond")

    from juggler.experiments import paper
    from juggler.experiments.protocol import (
        CONDITIONS,
        Protocol,
        ProtocolConfig,
        seed_summary,
    )
    from juggler.experiments.report import write_report
    from juggler.experiments.report.files import FILES as REPORT_FILES

    params = _world(world, settings)
    extra_seeds = _seed_list(other_seeds, seed)
    executor = _executor(jobs, scheduler)  # every check before the folder is made
    _writable_folder(out_dir, "--out", REPORT_FILES.values())
    config = ProtocolConfig(drops=drops, juggling_runs=runs, max_hits=max_hits,
                            first_hit_learner=first_hit_learner,
                            state_fit_hits=state_fit_hits)
    started = time.perf_counter()
    with LoggedProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TimeElapsedColumn(), console=console) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], total=total, completed=done)
            if done >= total:
                bar.stop_task(tasks[stage])  # a stage that ended early: full, clock stopped

        protocol = Protocol(params, seed=seed, config=config, progress=progress,
                            executor=executor)
        results = protocol.run()
        if extra_seeds:
            stage = "other seeds"
            progress(stage, 0, len(extra_seeds))
            others = executor.map(seed_summary, [(params, s, config) for s in extra_seeds],
                                  lambda n: progress(stage, n, len(extra_seeds)))
            results = dataclasses.replace(results, other_seeds=tuple(others))
        if beyond:
            from juggler.experiments.beyond import beyond_the_paper

            extra = beyond_the_paper(params, seed=seed, report_dir=out_dir, runs=beyond_runs,
                                     max_hits=beyond_max_hits, executor=executor,
                                     progress=lambda n, total: progress("beyond the paper",
                                                                        n, total))
            results = dataclasses.replace(results, beyond=extra)
    paths = write_report(results, out_dir)
    if as_json:
        emit_json(results.to_dict())
        return
    out = Console(width=_table_width())
    table = Table(title=f"juggler reproduce: {params.name}, seed {seed}")
    for col in ("condition", "mean hits (95\u00a0% CI)", "median", "min", "max", "capped",
                "paper mean"):
        table.add_column(col, overflow="fold")  # a narrow log wraps the CI, never cuts it
    for name in CONDITIONS:
        paper_mean = f"{paper.JUGGLING[name].mean:g}"
        stats = results.juggling.get(name)
        label = paper.CONDITION_LABELS[name]  # the report's words, not the JSON's key
        if stats is None:
            table.add_row(label, "not run", "-", "-", "-", "-", paper_mean)
            continue
        ci = _interval(stats.ci95, stats.runs)
        table.add_row(label, f"{stats.mean:.2f}{ci}", stats.median_text, str(stats.min),
                      str(stats.max), f"{stats.capped_runs} of {stats.runs} at {stats.max_hits}",
                      paper_mean)
    out.print(table)
    if results.state_model is None:
        out.print("The state-based model was not fitted: the constant-correction runs gave "
                  "fewer practice hits than its 6 coefficients (raise --runs or --max-hits).")
    passed = sum(c.passed for c in results.checks)
    # The report's run time is seed S's protocol; the other seeds and --beyond come on top.
    took = f"{results.elapsed_s:.0f} s"
    if extra_seeds or beyond:
        took += f" for seed {seed}'s protocol, {time.perf_counter() - started:.0f} s in all"
    out.print(f"checks passed: {passed} of {len(results.checks)}; "
              f"report: {paths['report']} ({took})")


def _table_width() -> int | None:
    """A wide table's width: the terminal's where there is one (None: rich measures it),
    else 200 columns, so that a log or a pager gets whole rows, not rich's 80."""
    return None if sys.stdout.isatty() else 200


def _as_typed(value: Any) -> str:
    """A learner parameter's value as ``--param`` reads it (TOML): true, 0.5, [0, 0, 0],
    "auto"; ``unset`` for None, which TOML cannot write (the parameter is left out)."""
    return "unset" if value is None else json.dumps(value)


def _in_command_line_words(text: str) -> str:
    """A parameter's docstring meaning in the command line's words: Python's True, False and
    None as ``--param`` writes them (true, false, and unset: left out)."""
    import re

    words = {"True": "true", "False": "false", "None": "unset"}
    return re.sub(r"\b(True|False|None)\b", lambda m: words[m.group(1)], text)


def _learner_help() -> str:
    from juggler.learning import LEARNERS

    return ("Learner choosing the aims: " + ", ".join(LEARNERS)
            + "; or your own class as module:Class or path/to/file.py:Class.")


learner_option = click.option("--learner", "learner_spec", default="none", show_default=True,
                              metavar="NAME", help=_learner_help())
param_option = click.option(
    "--param", "learner_params", multiple=True, metavar="KEY=VALUE",
    help="A learner parameter (repeatable), e.g. --param min_records=10; values are read as "
         "TOML (numbers, true, [0.1, 0, 0]), bare words as text.")


def _learner_factory(spec: str, params: tuple[str, ...]) -> Callable[[], Any]:
    """A factory of fresh learners; builds one now so that a bad name or parameter fails
    before any work."""
    from juggler.learning import LearnerSpecError, make_learner, parse_params

    try:
        kwargs = parse_params(params)
        make_learner(spec, **kwargs)
    except LearnerSpecError as exc:
        raise InputError(str(exc)) from None
    return lambda: make_learner(spec, **kwargs)


def _interval(ci: Any, runs: int, *, prefix: str = "", digits: int = 2) -> str:
    from juggler.experiments.results import interval_text

    return interval_text(ci, runs, prefix=prefix, digits=digits)


def _run_length_line(summary: dict[str, Any]) -> str:
    ci_text = _interval(summary["ci95"], len(summary["runs"]), prefix="95 % CI ")
    capped = summary["capped_runs"]
    cap_text = (f"; {capped} of {_runs(len(summary['runs']))} reached the cap of "
                f"{summary['max_hits_per_run']}" + (" (a lower bound)" if capped else ""))
    median_bound = " (a lower bound)" if 2 * capped >= len(summary["runs"]) else ""
    return (f"hits per run: mean {summary['mean_hits']:.2f}{ci_text}, median "
            f"{summary['median_hits']:g}{median_bound}, min {summary['shortest_run_hits']}, max "
            f"{summary['longest_run_hits']}{cap_text}")


def _print_juggle_summary(summary: dict[str, Any], title: str) -> None:
    table = Table(title=title)
    table.add_column("run", justify="right")
    table.add_column("hits", justify="right")
    table.add_column("mean error x, y, z (m)", justify="right")
    for i, run in enumerate(summary["runs"]):
        err = run["mean_error_m"]
        table.add_row(str(i + 1), str(run["hits"]),
                      "-" if err is None else ", ".join(f"{e:+.3f}" for e in err))
    out = Console(width=_table_width())
    out.print(table)
    rms = summary["landing_error_rms_m"]
    out.print(f"{_run_length_line(summary)}; landing error RMS "
              f"{'-' if rms is None else f'{rms:.3f} m'} (robot's own measurement)")
    _print_unseen_and_faults(out, summary)


def _print_unseen_and_faults(out: Console, summary: dict[str, Any]) -> None:
    """The lines under a juggling summary: what the robot could not see (ground truth), and
    the faults and refused hits, if there were any (the JSON has them always)."""
    from juggler.experiments.results import millimetres

    unseen = summary["unseen"]
    if unseen["measured_hits"]:
        out.print(f"unseen by the robot (ground truth): measured - true result "
                  f"{millimetres(unseen['measurement_bias_m'])}; the ball met the paddle at "
                  f"{millimetres(unseen['contact_mean_xy_m'])} on average, "
                  f"{1000 * unseen['contact_rms_m']:.0f} mm rms from its centre")
    faults = summary["faults"]
    if any(value for key, value in faults.items() if key != "refused_causes"):
        _print_faults(out, faults)


def _print_faults(out: Console, f: dict[str, Any]) -> None:
    """A run's (or runs') faults (``Faults.to_dict()``), then the refused hits by cause."""
    out.print(f"faults: nan {f['nan']}, instability {f['instability']}, contact buffer "
              f"full {f['contact_full']}, tunnelling {f['tunnelling']}, torque saturation "
              f"{f['torque_saturation']} ticks, refused hits {f['refused_hits']}, runs with "
              f"no hit planned {f['unplanned_runs']}")
    if f["unplanned_runs"]:
        out.print("no hit planned: the robot never saw enough of the dropped ball's fall to "
                  "plan a first hit (see cameras.frame_rate_hz and cameras.field_of_view_m "
                  "against release.height_m: juggler params)")
    causes = f["refused_causes"]
    if any("#" in cause for cause in causes):
        out.print("refused hits by cause (# stands for a measured value, which varies from hit "
                  "to hit):")
    for cause, n in causes.items():
        out.print(f"  {n:6d}  {cause}")


@main.command(short_help="Juggling runs with any learner: hits, 95 % CI.")
@world_option
@set_option
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=20, show_default=True,
              help="Juggling runs.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=100,
              show_default=True, help="End a run after this many successful hits (the cap).")
@learner_option
@param_option
@click.option("--learn", is_flag=True,
              help="Update each run's fresh learner after every measured hit (online); "
                   "without it the learner is used as built (a learner that needs data is "
                   "refused: it would aim at the target on every hit).")
@seed_option
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def juggle(world: str, settings: tuple[str, ...], runs: int, max_hits: int, learner_spec: str,
           learner_params: tuple[str, ...], learn: bool, seed: int, jobs: int | None,
           scheduler: str | None, as_json: bool) -> None:
    """Juggle: runs from the solenoid drop to the first miss; hits per run."""
    from juggler.experiments.juggle import juggle as run_juggle
    from juggler.experiments.juggle import summarize

    params = _world(world, settings)
    make = _learner_factory(learner_spec, learner_params)
    if not learn:
        _refuse_unfitted(make(), "without --learn it", "add --learn (each run's learner then "
                         "learns from its hits), or juggle a practice session's learner with "
                         "juggler evaluate --store FILE")
    with progress_bar("juggling", runs) as bar:
        task = bar.add_task("runs", total=runs)
        results = run_juggle(params, make, runs=runs, max_hits=max_hits, seed=seed,
                             online_learning=learn,
                             progress=lambda n: bar.update(task, completed=n),
                             executor=_executor(jobs, scheduler))
    summary = summarize(params.name, seed, results)
    summary.update(world_version=params.version, world_hash=params.parameter_hash())
    summary["learner"] = learner_spec
    summary["learner_params"] = _describe(make())["params"]
    summary["online_learning"] = learn
    summary["max_hits_per_run"] = max_hits
    if as_json:
        emit_json(summary)
        return
    _print_juggle_summary(summary, f"Juggling: {params.name}, learner {learner_spec}, "
                                   f"{_runs(runs)}, seed {seed}")


def _runs(n: int) -> str:
    """``1 run``, ``2 runs``."""
    from juggler.experiments.results import counted

    return counted(n, "run")


def _plain_text(docstring_text: str) -> str:
    """A docstring's words for the terminal: its ``literal`` quotes are markup there."""
    return docstring_text.replace("``", "")


def _refuse_unfitted(learner: Any, why: str, cure: str) -> None:
    """Refuse a learner that would aim at the target on every hit where nothing will teach
    it (``Learner.aims_at_target``: not fitted, or nothing learned and no starting
    correction): its runs would be no learning's, under its name (``why`` says why it would
    stay so, ``cure`` what to do). ``none`` is no learning by name, and is run."""
    from juggler.learning import NoLearner
    from juggler.learning.base import aims_at_target
    from juggler.learning.registry import learner_spec

    if isinstance(learner, NoLearner) or not aims_at_target(learner):
        return
    spec = learner_spec(learner)
    if not getattr(learner, "is_fitted", True):
        raise InputError(f"learner {spec!r} is not fitted: {why} would aim at the target on "
                         f"every hit, as no learning does; {cure}")
    start = (", or give it a starting correction with --param initial_correction=[dx,dy,dz]"
             if hasattr(learner, "initial_correction") else "")
    raise InputError(f"learner {spec!r} has learned nothing and starts from no correction: "
                     f"{why} would aim at the target on every hit, as no learning does; "
                     f"{cure}{start}")


def _describe(learner: Any) -> dict[str, Any]:
    from juggler.learning import describe_learner

    return describe_learner(learner)


@main.command(short_help="Practise while juggling; store every hit.")
@world_option
@set_option
@learner_option
@param_option
@click.option("--hits", type=WholeNumber(min=1, max=MAX_HITS), required=True,
              help="Practise until the learner has learned from this many measured hits.")
@seed_option
@click.option("--store", "store_path", type=click.Path(dir_okay=False), required=True,
              help="Experience store (SQLite) that every hit is written to as it happens.")
@click.option("--resume", is_flag=True,
              help="Continue the interrupted session in --store (same world, learner, seed).")
@click.option("--max-runs", "max_runs", type=WholeNumber(min=1, max=MAX_RUNS), default=None,
              help="Give up after this many runs [default: 10 x --hits, at most 1,000,000].")
@json_option
@friendly_errors
def practice(world: str, settings: tuple[str, ...], learner_spec: str,
             learner_params: tuple[str, ...], hits: int, seed: int, store_path: str,
             resume: bool, max_runs: int | None, as_json: bool) -> None:
    """Practise while juggling: learn after every hit, store every hit, relaunch after a miss."""
    from juggler.experiments.practice import default_max_runs
    from juggler.experiments.practice import practice as run_practice
    from juggler.experiments.store import ExperienceStore

    params = _world(world, settings)
    make = _learner_factory(learner_spec, learner_params)
    ExperienceStore.check_writable(store_path)
    on_interrupt(lambda: (
        f"every settled hit is in the store {store_path}; go on with the same command"
        + ("" if resume else " and --resume") if os.path.exists(store_path)
        else f"no store was made yet ({store_path}): the same command starts afresh"))
    on_learner_fault(lambda: (
        f"The store {store_path} keeps the hits practised so far by this code; the mended "
        "learner cannot resume it (a store records its learner's file): practise into "
        "another --store, or delete it." if os.path.exists(store_path) else None))
    with progress_bar("practising", hits) as bar:
        task = bar.add_task("hits learned", total=hits)
        summary = run_practice(
            params, make(), hits=hits, seed=seed, store_path=store_path, resume=resume,
            max_runs=max_runs, progress=lambda n, total: bar.update(task, completed=n),
            # The run too: a learner that no longer learns juggles on with no hit learned.
            on_run=lambda run, most: bar.update(
                task, description=f"hits learned (run {run + 1} of at most {most})"))
    if as_json:
        emit_json(summary.to_dict())
        if not summary.reached_goal:
            sys.exit(GOAL_NOT_REACHED)
        return
    out = Console()
    most = default_max_runs(hits) if max_runs is None else max_runs
    goal = ("reached" if summary.reached_goal
            else f"NOT reached: {_runs(summary.runs)} juggled, and --max-runs allows {most}")
    if summary.hits_learned > summary.hits_goal:  # a resumed store that had more already
        goal = "passed before this call: the store already held more; nothing practised"
    out.print(f"practice: {summary.world} v{summary.world_version}, learner "
              f"{learner_spec}, seed {seed}: learned from {summary.hits_learned} of "
              f"{summary.hits_goal} hits ({goal}) in {_runs(summary.runs)}, "
              f"{summary.elapsed_s:.0f} s")
    out.print(f"aimed at the target while the learner could not propose yet: "
              f"{summary.aimed_at_target_hits} hits")
    if summary.mean_hits is not None:
        ci_text = _interval(summary.ci95, summary.complete_runs, prefix="95 % CI ")
        stopped = summary.runs - summary.complete_runs
        out.print(f"hits per run over the {_runs(summary.complete_runs)} that ended by a miss: "
                  f"mean {summary.mean_hits:.2f}{ci_text}, median {summary.median_hits:g}; "
                  f"{stopped} of {_runs(summary.runs)} stopped at the goal, left out")
    out.print(f"store: {summary.store}: {summary.hits_stored} hits, records sha256 "
              f"{summary.records_sha256[:16]}...")
    if not summary.fitted:
        out.print(f"the learner is not fitted on {summary.hits_learned} hits (it still aims at "
                  "the target): evaluate, soak, video and view refuse it until it practises "
                  "on (--resume with a larger --hits)")
    _print_stability(summary.stability)
    if not summary.reached_goal:
        sys.exit(GOAL_NOT_REACHED)


@main.command(short_help="Fit a stored session's learner; juggle with it.")
@click.option("--store", "store_path", type=click.Path(dir_okay=False), required=True,
              help="Experience store of a practice session.")
@set_option
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=20, show_default=True,
              help="Evaluation runs, learning frozen.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=100,
              show_default=True, help="End a run after this many successful hits (the cap).")
@seed_option
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def evaluate(store_path: str, settings: tuple[str, ...], runs: int, max_hits: int, seed: int,
             jobs: int | None, scheduler: str | None, as_json: bool) -> None:
    """Fit the session's learner on its stored hits and juggle with learning frozen, in the
    session's world (changed for this evaluation by any --set)."""
    from juggler.experiments.practice import evaluate as run_evaluate

    with progress_bar("evaluating", runs) as bar:
        task = bar.add_task("runs", total=runs)
        summary = run_evaluate(store_path, runs=runs, max_hits=max_hits, seed=seed,
                               progress=lambda n: bar.update(task, completed=n),
                               executor=_executor(jobs, scheduler), settings=settings)
    if as_json:
        emit_json(summary)
        return
    _print_juggle_summary(summary, f"Evaluate {store_path}: {summary['world']}, learner "
                                   f"{summary['learner']['learner']} fitted on "
                                   f"{summary['fitted_on_hits']} hits, {_runs(runs)}, "
                                   f"seed {seed}")
    goal = summary["practice_goal"]
    if goal is not None and summary["fitted_on_hits"] < goal:
        at_max_runs = summary["practice_stopped_at_max_runs"]
        why = "it stopped at --max-runs" if at_max_runs else "interrupted?"
        Console().print(f"note: the session learned {summary['fitted_on_hits']} of its "
                        f"{goal}-hit goal ({why}); practise on with juggler practice "
                        "--resume" + (" and a larger --max-runs" if at_max_runs else ""))
    chosen = summary.get("state_variables")
    if chosen is not None:
        error = chosen["cv_error_m2"]
        Console().print(f"state variables ({chosen['features']}): "
                        f"{', '.join(chosen['selected']) or 'none (a constant correction)'}"
                        + ("" if error is None else f"; leave-one-out error {error:.3g} m²"))
    spot = summary.get("sweet_spot")
    if spot is not None:
        shift = ", ".join(f"{1000 * v:+.1f}" for v in spot["shift_m"])
        se = spot["centre_se_m"]
        Console().print(f"sweet spot: landing target moved by ({shift}) mm"
                        + ("" if se is None else f"; the peak's standard error "
                                                 f"{1000 * se:.1f} mm"))
    _print_stability(summary.get("stability"))


def _rho_text(rho: float | None) -> str:
    from juggler.learning.stability import convergence_text

    return ("has no ρ (its update is not an iteration Δaim += G e)" if rho is None
            else convergence_text(rho))


def _print_stability(stability: dict[str, Any] | None) -> None:
    """The session's ρ(I - J G): its learner's and each iterative learner's on its hits."""
    if stability is None:
        return
    if not stability["determined"]:
        Console().print(f"stability: the {stability['n_records']} hits on the face do not "
                        "determine J = ∂result/∂aim (their aims, the state's part taken out, "
                        f"vary too little in some direction: {stability['aim_information_m2']:.2g}"
                        f" m² against the identity prior's {stability['prior_weight_m2']:.2g}), "
                        "so no ρ(I − J G) is given")
        return
    others = ", ".join(f"{name} {rho:.2f}" for name, rho in stability["iterative"].items()
                       if rho is not None)
    Console().print(f"stability, ρ(I − J G) with J estimated from the {stability['n_records']} "
                    f"hits on the face: this learner {_rho_text(stability['rho'])}; for "
                    f"comparison, the iterative learners fitted to the same hits: {others} "
                    "(below 1 the error shrinks by that factor an iteration)")


learners_option = click.option(
    "--learners", "learner_specs", required=True, metavar="A,B,LABEL=C,...",
    help="Learners, by name or module:Class / file.py:Class; LABEL=SPEC names one (the same "
         "learner twice with other --param, e.g. polynomial,face=polynomial).")
learner_params_option = click.option(
    "--param", "learner_params", multiple=True, metavar="LABEL.KEY=VALUE",
    help="A parameter of the learner labelled LABEL (repeatable), e.g. --param "
         "face.face_only=true; values are read as TOML, bare words as text.")


def _learner_list(learner_specs: str,
                  params: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    """``--learners A,B,LABEL=C,...`` and ``--param LABEL.KEY=VALUE`` -> ``[(label,
    learner), ...]``, each label once; every parameter names a label of the list."""
    entries: list[tuple[str, str]] = []
    for part in (part.strip() for part in learner_specs.split(",")):
        label, equals, spec = part.partition("=")
        label, spec = (label.strip(), spec.strip()) if equals else (part, part)
        if not label or not spec:
            raise InputError(f"--learners: {part!r}: expected a learner or LABEL=LEARNER")
        if any(label == known for known, _ in entries):
            raise InputError(f"--learners: {label!r} given twice")
        entries.append((label, spec))
    by_label: dict[str, list[str]] = {label: [] for label, _ in entries}
    for setting in params:
        key, equals, value = setting.partition("=")
        label, dot, name = key.strip().rpartition(".")
        if not equals or not dot or not name:
            raise InputError(f"--param {setting!r}: expected LABEL.KEY=VALUE, a learner's "
                             f"label from --learners, e.g. polynomial.min_records=10")
        if label not in by_label:
            raise InputError(f"--param {setting!r}: no learner labelled {label!r} in "
                             f"--learners (labels: {', '.join(by_label)})")
        by_label[label].append(f"{name}={value}")
    return [(label, _learner_factory(spec, tuple(by_label[label]))())
            for label, spec in entries]


def _enough_practice(learners: list[tuple[str, Any]], hits: int, option: str) -> None:
    """:func:`juggler.experiments.compare.refuse_too_little_practice`, naming ``option``."""
    from juggler.experiments.compare import refuse_too_little_practice

    try:
        refuse_too_little_practice(learners, hits, option)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def seed_range(text: str, option: str = "--seeds") -> list[int]:
    """``"0-9"`` -> 0..9, ``"1,3,5"`` -> [1, 3, 5], mixed ``"0-2,7"``; one-line errors that
    name ``option``."""
    ranges: list[range] = []
    try:
        for part in text.split(","):
            low, sep, high = part.strip().partition("-")
            first, last = int(low), int(high) if sep else int(low)
            if first < 0 or last < 0:  # "0--2" reads as 0 to -2
                raise ValueError
            ranges.append(range(first, last + 1))
    except ValueError:
        raise InputError(f"{option} {text!r}: expected seeds >= 0 as 0-9, 1,3,5 or 0-2,7"
                         ) from None
    for r in ranges:
        if not r:  # high below low
            raise InputError(f"{option} {text!r}: the range {r.start}-{r.stop - 1} runs "
                             f"backwards; expected low-high, e.g. {r.stop - 1}-{r.start}")
    count = sum(len(r) for r in ranges)  # before any list is made
    if count > MAX_RUNS:
        raise InputError(f"{option} {text!r}: {count} seeds, at most {MAX_RUNS}")
    seeds = [seed for r in ranges for seed in r]
    if len(set(seeds)) != len(seeds):
        raise InputError(f"{option} {text!r}: each seed once")
    return seeds


@main.command(short_help="Learners x worlds x seeds: practise, evaluate.")
@learners_option
@learner_params_option
@click.option("--worlds", "world_specs", default=DEFAULT_WORLD, show_default=True,
              metavar="W1,W2,...", help="Built-in worlds or TOML world files.")
@set_option
@click.option("--seeds", "seed_text", default="0-9", show_default=True, metavar="0-9",
              help="One practice session and evaluation per seed.")
@click.option("--practice-hits", "practice_hits", type=WholeNumber(min=1, max=MAX_HITS),
              default=300,
              show_default=True, help="Hits each learner practises on per world and seed.")
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=20, show_default=True,
              help="Evaluation runs per learner, world and seed.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=100,
              show_default=True, help="End an evaluation run after this many hits (the cap).")
@jobs_option
@scheduler_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="juggler-compare",
              show_default=True, help="Folder for the table, figures, JSON, CSV and stores.")
@click.option("--floor/--no-floor", "with_floor", default=True, show_default=True,
              help="Also juggle each world's noise-only twin on the same evaluation runs: "
                   "the noise floor the learners are read against.")
@click.option("--physical-twin/--no-physical-twin", "with_physical", default=False,
              show_default=True,
              help="Also juggle each world's physical twin (its noise, ball, air and paddle "
                   "contact on the ideal world: a robot calibrated perfectly) on the same "
                   "evaluation runs.")
@json_option
@friendly_errors
def compare(learner_specs: str, learner_params: tuple[str, ...], world_specs: str,
            settings: tuple[str, ...], seed_text: str,
            practice_hits: int, runs: int, max_hits: int, jobs: int | None,
            scheduler: str | None, out_dir: str, with_floor: bool, with_physical: bool,
            as_json: bool) -> None:
    """Practise every learner in every world with every seed, then evaluate it: mean hits
    with 95 % CIs, survival curves."""
    from juggler.experiments.compare import FILES, convergence_lines
    from juggler.experiments.compare import compare as run_compare
    from juggler.experiments.results import counted, millimetres, session_interval_text

    learners = _learner_list(learner_specs, learner_params)
    _enough_practice(learners, practice_hits, f"--practice-hits {practice_hits}")
    worlds = [_world(part.strip(), settings) for part in world_specs.split(",")]
    names = [w.name for w in worlds]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise InputError(f"--worlds {world_specs!r}: each world once (named "
                         f"{', '.join(map(repr, twice))} more than once; a world file's "
                         f"name = ... names its world)")
    seeds = seed_range(seed_text)
    executor = _executor(jobs, scheduler)  # every check before the folder is made
    _writable_folder(out_dir, "--out", FILES.values(), folders=("stores",))
    on_interrupt(_sweep_hint(out_dir, scheduler))
    total = (len(learners) + with_floor + with_physical) * len(worlds) * len(seeds)
    with progress_bar("practise + evaluate", total) as bar:
        task = bar.add_task("sessions", total=total)
        comparison = run_compare(learners, worlds, seeds=seeds, practice_hits=practice_hits,
                                 runs=runs, max_hits=max_hits, out_dir=out_dir,
                                 executor=executor, floor=with_floor,
                                 physical_twin=with_physical,
                                 progress=lambda n: bar.update(task, completed=n))
    if as_json:
        emit_json(comparison.to_dict())
        return
    table = Table(title=f"juggler compare: {counted(len(seeds), 'seed')} x {_runs(runs)}, practice "
                        f"{practice_hits} hits")
    for col in ("learner", "world", "mean hits (95 % CI of runs)", "95 % CI of seeds",
                "median", "capped", "unseen: measured - true result",
                "met the paddle at (mean)"):
        table.add_column(col, overflow="fold")  # a narrow log wraps the CI, never cuts it
    for (learner, world), stats in comparison.pooled.items():
        ci = _interval(stats.ci95, stats.runs)
        unseen = comparison.unseen(learner, world)
        bias, mean = unseen.measurement_bias_m, unseen.contact_mean_xy_m
        table.add_row(learner, world, f"{stats.mean:.2f}{ci}", session_interval_text(stats),
                      stats.median_text,
                      f"{stats.capped_runs} of {stats.runs} at {stats.max_hits}",
                      millimetres(bias), millimetres(mean))
    Console(width=_table_width()).print(table)
    Console().print("The runs' interval is for the learners these seeds practised; the "
                    "seeds' (the session as the unit) is for the learner: judge learners "
                    "by it.")
    if any(stats.capped_runs for stats in comparison.pooled.values()):
        Console().print("A row with capped runs has a mean that is a lower bound (a capped "
                        "run would have gone on).")
    practised = [e for e in comparison.entries if e.store]  # not the floor's or twin's
    short = [e for e in practised if e.practice_hits < practice_hits]
    if short:
        listed = "; ".join(f"{e.learner} on {e.world}, seed {e.seed}: {e.practice_hits}"
                           for e in short[:5]) + ("; ..." if len(short) > 5 else "")
        Console().print(f"note: {len(short)} of {counted(len(practised), 'session')} learned "
                        f"fewer than the {practice_hits} practice hits asked for ({listed}): "
                        "its practice reached its limit of runs first (default_max_runs: "
                        "swings refused or missed at once), and it was evaluated as it "
                        "learned (practice_hits in compare.json and compare.csv)")
    for line in convergence_lines(comparison.entries):
        Console().print(f"{line} (J estimated from each session's records; below 1 the "
                        "iteration converges)")
    Console().print(f"written to {out_dir}: {', '.join(FILES.values())}, stores/")


@main.command(short_help="A world's noise floor (its noise-only twin).")
@world_option
@set_option
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=30, show_default=True,
              help="Runs of the twin, without learning.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=2000,
              show_default=True, help="End a run after this many hits (the cap).")
@click.option("--twin", type=click.Choice(["noise", "physical"]), default="noise",
              show_default=True,
              help="The noise-only twin (ideal + the world's random terms: the noise floor), "
                   "or the physical twin (also the world's ball, air and paddle contact).")
@seed_option
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def floor(world: str, settings: tuple[str, ...], runs: int, max_hits: int, twin: str,
          seed: int, jobs: int | None, scheduler: str | None, as_json: bool) -> None:
    """The world's noise floor: its noise-only twin (ideal + its random terms), no learning."""
    from juggler.experiments.floor import noise_floor
    from juggler.world.twins import kept_terms

    params = _world(world, settings)
    # The twin keeps only some of the world's terms: a --set of any other would change
    # nothing, which the user would not see.
    kept = set(kept_terms(twin))
    for setting in settings:
        key = setting.partition("=")[0].strip()
        if key not in kept:
            raise InputError(
                f"--set {setting}: the {'noise-only' if twin == 'noise' else twin} twin does "
                f"not keep {key} (it is the ideal world "
                f"with only the world's {'random and physical' if twin == 'physical' else 'random'}"
                f" terms: {', '.join(sorted(kept))}), so it would change nothing")
    with progress_bar(f"{twin} twin", runs) as bar:
        task = bar.add_task("runs", total=runs)
        summary = noise_floor(params, runs=runs, max_hits=max_hits, seed=seed,
                              progress=lambda n: bar.update(task, completed=n),
                              executor=_executor(jobs, scheduler), twin=twin)
    if as_json:
        emit_json(summary)
        return
    out = Console()
    terms = {**summary["random_terms"], **summary.get("physical_terms", {})}
    title = "physical twin" if twin == "physical" else "noise floor"
    out.print(f"{title} of {params.name} (v{params.version}): {summary['world']}'s "
              f"{'noise-only' if twin == 'noise' else twin} twin "
              f"({summary['twin_base']} + {', '.join(f'{k} = {v:g}' for k, v in terms.items())}"
              f"), no learning, {_runs(runs)}, seed {seed}")
    out.print(_run_length_line(summary))
    _print_unseen_and_faults(out, summary)


@main.command(short_help="What limits performance: each imperfection's share.")
@world_option
@set_option
@click.option("--mode", type=click.Choice(["alone", "removed"]), default="alone",
              show_default=True,
              help="Each imperfection alone on the world's noise-only twin, or removed from "
                   "the world.")
@click.option("--drops", type=WholeNumber(min=2, max=MAX_RUNS), default=10, show_default=True,
              help="Drops per condition, each hit once with the aim at the target: the "
                   "condition's first-hit error.")
@click.option("--runs", type=WholeNumber(min=2, max=MAX_RUNS), default=10, show_default=True,
              help="Runs without learning per condition.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=100,
              show_default=True, help="End a run after this many hits (the cap).")
@seed_option
@jobs_option
@scheduler_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="juggler-budget",
              show_default=True, help="Folder for budget.md, budget.png, budget.json.")
@json_option
@friendly_errors
def budget(world: str, settings: tuple[str, ...], mode: str, drops: int, runs: int,
           max_hits: int, seed: int, jobs: int | None, scheduler: str | None, out_dir: str,
           as_json: bool) -> None:
    """What limits performance: each imperfection's share of the gap to the noise floor."""
    from pathlib import Path

    from juggler.experiments.budget import (
        FILES,
        TABLE_COLUMNS,
        error_budget,
        footnote,
        table_rows,
        table_title,
        write_files,
    )

    params = _world(world, settings)
    executor = _executor(jobs, scheduler)
    _writable_folder(out_dir, "--out", FILES.values())
    with progress_bar("error budget", 1) as bar:
        task: list = []  # added at the first count, which brings the total (a log's line
        # for a task of unknown size would have none)

        def advance(n: int, total: int) -> None:
            if not task:
                task.append(bar.add_task("runs", total=total))
            bar.update(task[0], completed=n, total=total)

        result = error_budget(params, mode=mode, drops=drops, runs=runs, max_hits=max_hits,
                              seed=seed, executor=executor, progress=advance)
    paths = write_files(result, Path(out_dir))
    if as_json:
        emit_json(result.to_dict())
        return
    table = Table(title=table_title(result))
    for column in TABLE_COLUMNS:
        table.add_column(column, justify="right" if column == "share of the gap" else "left",
                         overflow="fold")  # a world's name with its settings is one long word
    for row in table_rows(result):
        table.add_row(*row)
    out = Console()
    out.print(table)
    out.print(footnote(result))
    out.print(f"written to {out_dir}: {', '.join(p.name for p in paths.values())}")


@main.command(short_help="Juggle many hits and count the faults.")
@world_option
@set_option
@learner_option
@param_option
@click.option("--store", "store_path", type=click.Path(dir_okay=False), default=None,
              help="Soak a practice session's learner, fitted on its stored hits, in its "
                   "world.")
@click.option("--hits", type=WholeNumber(min=1, max=MAX_HITS), default=10_000, show_default=True,
              help="Successful hits to juggle, relaunching the ball after each miss.")
@click.option("--max-runs", "max_runs", type=WholeNumber(min=1, max=MAX_RUNS), default=None,
              help="Stop after this many runs even if the hits are not reached "
                   "[default: 10 x --hits, at most 1,000,000].")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=1000,
              show_default=True,
              help="End a run after this many hits (the cap) and launch the next; the last "
                   "run is counted whole, so the hits may pass --hits. A cap above --hits is "
                   "lowered to --hits (no one run need go past the goal), and the report "
                   "gives the cap used.")
@seed_option
@jobs_option
@scheduler_option
@json_option
@friendly_errors
def soak(world: str, settings: tuple[str, ...], learner_spec: str,
         learner_params: tuple[str, ...], store_path: str | None, hits: int,
         max_runs: int | None, max_hits: int, seed: int, jobs: int | None,
         scheduler: str | None, as_json: bool) -> None:
    """Juggle many hits and count what goes wrong: NaN, instability, tunnelling, torque
    saturation, refused hits."""
    from juggler.experiments.soak import soak as run_soak

    executor = _executor(jobs, scheduler)  # refused before a stored learner is fitted
    params, learner = _run_learner(world, settings, learner_spec, learner_params, store_path)
    _refuse_unfitted(learner, "a soak juggles with learning frozen, so it",
                     "soak a practice session's learner with --store FILE")
    with progress_bar("soak", hits) as bar:
        task = bar.add_task("hits", total=hits)
        result = run_soak(params, learner, hits=hits, seed=seed, max_runs=max_runs,
                          max_hits_per_run=max_hits, executor=executor,
                          progress=lambda n: bar.update(task, completed=n))
    if as_json:
        emit_json(result.to_dict())
        if not result.reached_goal:
            sys.exit(GOAL_NOT_REACHED)
        return
    f = result.faults
    out = Console()
    out.print(f"soak: {result.world} v{result.world_version}, learner "
              f"{result.learner['learner']}, {result.hits} hits in {_runs(result.runs)} "
              f"({result.planned_hits} planned), seed {seed}")
    if not result.reached_goal:
        out.print(f"goal not reached: stopped after {_runs(result.max_runs)} (--max-runs) with "
                  f"{result.hits} of {result.hits_goal} hits")
    lengths = result.run_lengths
    ci = _interval(lengths.ci95, lengths.runs, prefix="95 % CI ")
    out.print(f"hits per run: mean {lengths.mean:.2f}{ci}, {lengths.capped_runs} of "
              f"{_runs(lengths.runs)} capped at {lengths.max_hits}"
              + (" (--max-hits lowered to --hits)" if lengths.max_hits < max_hits else "")
              + (", so the mean is a lower bound" if lengths.capped_runs else ""))
    _print_faults(out, f.to_dict())
    if not result.reached_goal:
        sys.exit(GOAL_NOT_REACHED)


@main.command(short_help="Every registered learner: parameters, source.")
@click.argument("name", required=False)
@click.option("--json", "as_json", is_flag=True,
              help="Print JSON instead of a table: a list of every learner, or NAME's object.")
@friendly_errors
def learners(name: str | None, as_json: bool) -> None:
    """Every registered learner: its parameters with their defaults, what it does, its source.
    With NAME, that learner's parameters one per line, with their meaning and valid values."""
    from juggler.learning.registry import LEARNERS, learner_catalogue, learner_entry

    def plain(entry: dict) -> dict:  # the docstrings' ``literal`` quotes are markup
        return {**entry, "summary": _plain_text(entry["summary"]),
                "parameter_help": {k: _plain_text(v) for k, v in entry["parameter_help"].items()}}

    if name is not None:
        if name not in LEARNERS and ":" not in name:
            raise InputError(f"no registered learner {name!r}; the registered ones: "
                             f"{', '.join(LEARNERS)}; or name your own as module:Class or "
                             "path/to/file.py:Class")
        entry = plain(learner_entry(name))
        if as_json:
            emit_json(entry)
            return
        out = Console(width=120)
        out.print(f"{name}: {entry['summary']}\nsource: {entry['source']}\n"
                  f"class: {entry['class']}", markup=False, highlight=False)
        if not entry["parameters"]:
            out.print("parameters: none")
            return
        out.print(f"--learner {name} --param KEY=VALUE:", markup=False, highlight=False)
        table = Table()
        for col in ("parameter", "default", "meaning"):
            table.add_column(col, overflow="fold")
        for key, default in entry["parameters"].items():
            table.add_row(key, _as_typed(default),
                          _in_command_line_words(entry["parameter_help"][key] or "-"))
        out.print(table)
        if any(v is None for v in entry["parameters"].values()):
            out.print("unset: leave the parameter out (None from Python).")
        return
    catalogue = [plain(entry) for entry in learner_catalogue()]
    if as_json:
        emit_json(catalogue)
        return
    table = Table(title="Learners (--learner NAME --param KEY=VALUE)")
    for col in ("name", "parameters", "what it does", "source"):
        table.add_column(col)
    for entry in catalogue:
        params = ", ".join(f"{k}={_as_typed(v)}" for k, v in entry["parameters"].items())
        table.add_row(entry["name"], params or "-", entry["summary"], entry["source"])
    out = Console(width=_table_width())
    out.print(table)
    out.print("Each parameter's meaning and valid values: juggler learners NAME.")


@main.command(short_help="Learning curves: mean hits against practice hits.")
@learners_option
@learner_params_option
@world_option
@set_option
@click.option("--seeds", "seed_text", default="0-4", show_default=True, metavar="0-4",
              help="One practice session per learner and seed.")
@click.option("--budgets", "budget_text", default="25,50,100,200", show_default=True,
              metavar="N1,N2,...", help="Practice hits after which each learner is evaluated.")
@click.option("--runs", type=WholeNumber(min=1, max=MAX_RUNS), default=10, show_default=True,
              help="Evaluation runs per learner, seed and budget.")
@click.option("--max-hits", "max_hits", type=WholeNumber(min=1, max=MAX_HITS), default=500,
              show_default=True, help="End an evaluation run after this many hits (the cap).")
@jobs_option
@scheduler_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="juggler-curve",
              show_default=True, help="Folder for learning_curve.png, curve.json, stores.")
@json_option
@friendly_errors
def curve(learner_specs: str, learner_params: tuple[str, ...], world: str,
          settings: tuple[str, ...], seed_text: str,
          budget_text: str, runs: int, max_hits: int, jobs: int | None, scheduler: str | None,
          out_dir: str, as_json: bool) -> None:
    """Learning curves: mean hits (95 % CI) against practice hits, one curve per learner."""
    from juggler.experiments.curve import FILES, learning_curves
    from juggler.experiments.results import counted, session_interval_text

    learners = _learner_list(learner_specs, learner_params)
    try:
        budgets = [int(b) for b in budget_text.split(",")]
    except ValueError:
        raise InputError(f"--budgets {budget_text!r}: expected whole numbers, e.g. 25,50,100"
                         ) from None
    if min(budgets) < 1 or max(budgets) > MAX_HITS:
        raise InputError(f"--budgets {budget_text!r}: each budget in [1, {MAX_HITS}]")
    if len(set(budgets)) != len(budgets):
        raise InputError(f"--budgets {budget_text!r}: each budget once")
    _enough_practice(learners, min(budgets), f"--budgets {budget_text}")
    params = _world(world, settings)
    seeds = seed_range(seed_text)
    executor = _executor(jobs, scheduler)
    _writable_folder(out_dir, "--out", FILES.values(), folders=("stores",))
    on_interrupt(_sweep_hint(out_dir, scheduler))
    total = len(learners) * len(seeds)
    with progress_bar("learning curves", total) as bar:
        task = bar.add_task("sessions", total=total)
        curves = learning_curves(learners, params, seeds=seeds, budgets=budgets, runs=runs,
                                 max_hits=max_hits, out_dir=out_dir, executor=executor,
                                 progress=lambda n: bar.update(task, completed=n))
    if as_json:
        emit_json(curves.to_dict())
        return
    table = Table(title=f"Learning curves: {params.name}, {counted(len(seeds), 'seed')} x "
                        f"{_runs(runs)}")
    table.add_column("learner")
    for budget in curves.settings["budgets"]:
        table.add_column(f"{budget} hits", justify="right", overflow="fold")
    for label in curves.settings["learners"]:
        cells = []
        for budget in curves.settings["budgets"]:
            stats = curves.points[(label, budget)]
            ci = _interval(stats.ci95, stats.runs, digits=1)  # the mean's precision
            cells.append(f"{stats.mean:.1f}{ci}; seeds "
                         f"{session_interval_text(stats, digits=1)}; "
                         f"{stats.capped_runs} of {stats.runs} capped")
        table.add_row(label, *cells)
    Console(width=_table_width()).print(table)
    Console().print(f"cells: mean hits (95 % CI of runs); 95 % CI of seeds (the session as "
                    f"the unit: judge learners by it); the runs capped at {max_hits} (a "
                    "capped mean is a lower bound)")
    Console().print(f"written to {out_dir}: learning_curve.png, curve.json, stores/")


def _run_learner(world: str, settings: tuple[str, ...], learner_spec: str,
                 learner_params: tuple[str, ...], store_path: str | None,
                 check: Callable[[WorldParams], None] | None = None):
    """The world and learner of a watched run: as given, or a practice session's (its world
    and its learner fitted on its stored hits) with ``--store``; ``check(world)`` refuses
    the command's other options first, before the learner is made or fitted."""
    if store_path is None:
        params = _world(world, settings)
        if check is not None:
            check(params)
        return params, _learner_factory(learner_spec, learner_params)()
    from juggler.experiments.practice import fitted_learner, stored_world
    from juggler.experiments.store import ExperienceStore

    ctx = click.get_current_context()
    given = [option for name, option in (("world", "--world"), ("learner_spec", "--learner"),
                                         ("learner_params", "--param"))
             if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT]
    if given:
        raise InputError(f"--store brings its own world and learner: drop {', '.join(given)}")
    with ExperienceStore.open(store_path) as store:
        # The settings first: a bad --set is refused before the seconds a learner such as
        # sweetspot takes to fit.
        params = apply_settings(stored_world(store), settings)
        if check is not None:
            check(params)
        # Before any bar, saying what the wait is.
        console.print(f"{store_path}: fitting its learner on its stored hits",
                      markup=False, highlight=False, soft_wrap=True)
        learner, _ = fitted_learner(store)
    return params, learner


@main.command(short_help="Render a run to MP4 or GIF.")
@world_option
@set_option
@learner_option
@param_option
@click.option("--store", "store_path", type=click.Path(dir_okay=False), default=None,
              help="Render a practice session's learner, fitted on its stored hits, in its "
                   "world.")
@click.option("--hits", type=WholeNumber(min=1, max=MAX_HITS), default=10, show_default=True,
              help="End the run after this many successful hits.")
@seed_option
@click.option("--out", "out_path", type=click.Path(dir_okay=False), default="run.mp4",
              show_default=True, help="Video file: .mp4 or .gif.")
@click.option("--fps", type=float, default=None,
              help="Frames per second: the camera rate divided by a whole number "
                   "[default: the camera rate].")
@click.option("--width", type=WholeNumber(min=16, max=4096), default=480, show_default=True,
              help="Width of the scene (px); the camera images are added beside it.")
@click.option("--height", type=WholeNumber(min=16, max=4096), default=360, show_default=True,
              help="Height of the scene (px).")
@click.option("--learn", is_flag=True, help="Update the learner after every measured hit.")
@friendly_errors
def video(world: str, settings: tuple[str, ...], learner_spec: str,
          learner_params: tuple[str, ...], store_path: str | None, hits: int, seed: int,
          out_path: str, fps: float | None, width: int, height: int, learn: bool) -> None:
    """Render a run to MP4 or GIF: the scene, the two cameras' binary images, the hit count."""
    if not out_path.strip():
        raise InputError("--out '': expected a video file name ending in .mp4 or .gif")
    if out_path.endswith(("/", os.sep)):
        raise InputError(f"--out {out_path!r} names a folder (it ends in /): expected a video "
                         "file name ending in .mp4 or .gif")
    choose_headless_gl()  # again: a caller may have cleared it since juggler loaded
    from juggler.experiments.video import check_video_options

    def check_options(params: WorldParams) -> None:
        try:
            check_video_options(params, out=out_path, fps=fps, hits=hits, width=width,
                                height=height)
        except ValueError as exc:  # in the command line's words: "--fps must be ..."
            name = str(exc).split(" ", 1)[0]
            raise InputError(f"--{exc}" if name in ("fps", "hits", "width", "height")
                             else str(exc)) from None

    params, learner = _run_learner(world, settings, learner_spec, learner_params, store_path,
                                   check=check_options)
    if not learn:
        _refuse_unfitted(learner, "without --learn it", "add --learn, or watch a practice "
                         "session's learner with --store FILE")
    try:
        from juggler.experiments.results import counted
        from juggler.experiments.video import RenderUnavailable, render_run

        with progress_bar("rendering", hits) as bar:
            task = bar.add_task("hits", total=hits)
            summary = render_run(params, learner, hits=hits, seed=seed, out=out_path,
                                 fps=fps, width=width, height=height, online_learning=learn,
                                 progress=lambda n: bar.update(task, completed=n))
    except (RenderUnavailable, ValueError, RuntimeError) as exc:
        raise InputError(str(exc)) from None
    # soft_wrap: a long path is not broken across lines (nor split from its colon)
    Console().print(f"{summary.path}: {summary.duration_s:.1f} s, {summary.frames} frames, "
                    f"{summary.width}x{summary.height} px at {summary.fps:g} fps; "
                    f"{counted(summary.hits, 'hit')} (rendered in {summary.wall_s:.1f} s)",
                    soft_wrap=True)


@main.command(short_help="Watch a run in MuJoCo's viewer (needs a screen).")
@world_option
@set_option
@learner_option
@param_option
@click.option("--store", "store_path", type=click.Path(dir_okay=False), default=None,
              help="Watch a practice session's fitted learner in its world.")
@click.option("--hits", type=WholeNumber(min=1, max=MAX_HITS), default=100, show_default=True,
              help="End the run after this many successful hits.")
@seed_option
@friendly_errors
def view(world: str, settings: tuple[str, ...], learner_spec: str,
         learner_params: tuple[str, ...], store_path: str | None, hits: int,
         seed: int) -> None:
    """Watch a run in MuJoCo's interactive viewer (needs a screen)."""
    from juggler.experiments.video import NoDisplayError, require_display
    from juggler.experiments.video import view as open_viewer

    try:
        require_display()  # before a store's learner is fitted, which may take seconds
        params, learner = _run_learner(world, settings, learner_spec, learner_params,
                                       store_path)
        open_viewer(params, learner, seed=seed, hits=hits)
    except NoDisplayError as exc:
        raise InputError(str(exc)) from None


@main.command(short_help="Every world parameter: meaning, unit, range.")
@click.option("--world", "world", default=None,
              help="Also show this world's values (built-in name or TOML file).")
@click.option("--set", "settings", multiple=True, metavar="SECTION.KEY=VALUE",
              callback=_settings_have_values,
              help="Show the values with this parameter changed, e.g. --set "
                   f"cameras.latency_s=0.02 (repeatable; without --world, {DEFAULT_WORLD}'s).")
@click.option("--json", "as_json", is_flag=True,
              help="Print a JSON array, one object per parameter, instead of a table "
                   "(with --world or --set, each has the world's name and its value under "
                   "'world' and 'value').")
@friendly_errors
def params(world: str | None, settings: tuple[str, ...], as_json: bool) -> None:
    """List every world parameter: meaning, unit, default, allowed range."""
    rows = describe_parameters()
    if settings and world is None:
        world = DEFAULT_WORLD  # the values the settings change are the default world's
    label = None
    if world is not None:
        chosen = _world(world, settings)
        label, values = chosen.name, chosen.to_dict()
        # Fixed keys, not the world's name: a world may be named "default" or "key".
        for row in rows:
            section, key = row["key"].split(".")
            row["world"], row["value"] = label, values[section][key]
    if as_json:
        emit_json(rows)
        return
    ideal = load_world("ideal")
    departures = ", ".join(f"{row['key']} = {ideal.value(row['key'])}" for row in rows
                           if ideal.value(row["key"]) != row["default"])
    table = Table(title="World parameters (defaults = the ideal world"
                        + (f" but {departures})" if departures else ")"))
    for col in ("key", "unit", "default", *([label] if label else []), "range", "meaning"):
        table.add_column(col)
    for row in rows:
        rng = (" | ".join(row["choices"]) if row["choices"]
               else f"[{row['low']}, {row['high']}]")
        if row["limit"]:
            rng += f"; {row['limit']}"
        extra = [str(row["value"])] if label else []
        table.add_row(row["key"], row["unit"], str(row["default"]), *extra, rng, row["doc"])
    Console(width=_table_width()).print(table)


@main.command(short_help="Speed against bare mujoco.mj_step, same model.")
@world_option
@set_option
@click.option("--repeats", type=WholeNumber(min=1, max=100), default=3, show_default=True,
              help="Measure each figure this many times and keep the median repeat.")
@click.option("--profile", type=WholeNumber(min=1), default=None, metavar="N",
              help="Also profile the long runs (cProfile) and list their N costliest "
                   "functions by own time.")
@json_option
@friendly_errors
def bench(world: str, settings: tuple[str, ...], repeats: int, profile: int | None,
          as_json: bool) -> None:
    """Speed of the world (and closed loop) against bare mujoco.mj_step on the same model."""
    from juggler.experiments.bench import bench_report

    params = _world(world, settings)
    with progress_bar("benchmarking", 1) as bar:
        task: list = []  # added at the first count, which brings the total

        def advance(n: int, total: int) -> None:
            if not task:
                task.append(bar.add_task(
                    "measurements (short runs, free flight, long runs"
                    + (", profile)" if profile else ")"), total=total))
            bar.update(task[0], completed=n, total=total)

        result = bench_report(params, repeats=repeats, profile=profile, progress=advance)
    if as_json:
        emit_json(result)
        return
    loop, long_runs, w = result["closed_loop"], result["long_runs"], result["world"]
    table = Table(title=f"juggler bench ({params.name}" + (
        f", the repeat with the median ratio of {repeats})" if repeats > 1 else ")"))
    table.add_column("benchmark")
    table.add_column("juggler (s)", justify="right")
    table.add_column("bare mj_step (s)", justify="right")
    table.add_column("ratio", justify="right")
    table.add_row(f"closed loop: {loop['hits']} hits in {loop['runs']} runs",
                  f"{loop['closed_loop_s']:.3f}", f"{loop['bare_mj_step_s']:.3f}",
                  f"{loop['ratio']:.2f}")
    table.add_row(f"long runs: {long_runs['hits']} hits in {long_runs['runs']} runs "
                  f"({long_runs['learner']}; mean {long_runs['mean_hits']:.1f}"
                  f"{_interval(long_runs['ci95'], long_runs['runs'], prefix='95 % CI ', digits=1)}"
                  f"; {long_runs['capped_runs']} of {long_runs['runs']} "
                  f"at the cap of {long_runs['max_hits']}), CPU",
                  f"{long_runs['closed_loop_cpu_s']:.3f}",
                  f"{long_runs['bare_fixed_step_cpu_s']:.3f}", f"{long_runs['ratio']:.2f}")
    table.add_row("world: free flight + 2 cameras", f"{w['world_s']:.3f}",
                  f"{w['bare_mj_step_s']:.3f}", f"{w['ratio']:.2f}")
    Console(width=_table_width()).print(table)
    Console().print(f"long runs: {long_runs['hits_per_s']:.1f} hits per CPU-second "
                    f"(bare fixed step: {long_runs['bare_fixed_step_hits_per_s']:.1f}); "
                    f"{long_runs['ms_per_hit']:.1f} ms a hit, of which physics (mj_step) "
                    f"{long_runs['physics_ms_per_hit']:.1f} ms; ratio over the repeats "
                    f"{long_runs['ratio_min_max'][0]:.2f}-{long_runs['ratio_min_max'][1]:.2f}; "
                    f"with no Python around the physics at all: "
                    f"{long_runs['physics_only_hits_per_s']:.0f} hits per second, ratio "
                    f"{long_runs['physics_only_ratio']:.2f}"
                    + ("" if long_runs["python_only_hits_per_s"] is None else
                       f"; with no physics at all: {long_runs['python_only_hits_per_s']:.0f} hits "
                       "per CPU-second"))
    goals = result["targets"]
    verdicts = []
    for key, label, digits in (("hits_per_s", "hits per CPU-second", 1), ("ratio", "ratio", 2)):
        goal = goals[key]
        verdicts.append(f"{label} at least {goal['target']:g}: "
                        f"{'met' if goal['met'] else 'missed'} ({goal['measured']:.{digits}f})")
    Console().print(f"targets (set for {goals['world']}, docs/speed.md): " + "; ".join(verdicts))
    if profile:
        prof = result["profile"]
        table = Table(title=f"long runs under cProfile: {prof['hits']} hits, "
                            f"{prof['profiled_s']:.1f} s (the profiler inflates Python calls)")
        for column in ("function", "calls", "own s", "own share", "cumulative s"):
            table.add_column(column, justify="left" if column == "function" else "right")
        for row in prof["top"]:
            table.add_row(row["function"], str(row["calls"]), f"{row['own_s']:.3f}",
                          f"{100 * row['own_share']:.1f} %", f"{row['cumulative_s']:.3f}")
        Console(width=140).print(table)  # whole function names, even without a terminal


if __name__ == "__main__":  # pragma: no cover
    main()
