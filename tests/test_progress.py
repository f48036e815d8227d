"""Progress in a log: plain lines where stderr is not a terminal, a live bar where it is."""

from __future__ import annotations

import io
import json
import time

from click.testing import CliRunner
from rich.console import Console

from juggler.cli import main
from juggler.progress import LoggedProgress, log_line


def _log_console() -> tuple[Console, io.StringIO]:
    stream = io.StringIO()
    return Console(file=stream, force_terminal=False, width=200), stream


def test_log_line_counts_the_unit_and_the_share_done():
    assert log_line("juggling", "runs", 3, 10, 65.9) == \
        "juggling: 3/10 runs (30 %), 0:01:05 elapsed"
    assert log_line("beyond the paper", "", 7, 7, 3725) == \
        "beyond the paper: 7/7 (100 %), 1:02:05 elapsed"
    assert log_line("benchmarking", "short and long runs", 0, None, 0) == \
        "benchmarking: short and long runs, 0:00:00 elapsed"


def test_a_log_gets_a_line_at_the_first_count_and_at_the_end_and_none_between():
    console, stream = _log_console()
    with LoggedProgress(console=console, title="juggling", log_interval_s=3600.0) as bar:
        assert bar.logs
        task = bar.add_task("runs", total=4)
        assert stream.getvalue() == ""  # nothing before the work starts (an error's line)
        for n in range(0, 5):
            bar.update(task, completed=n)
        bar.update(task, completed=4)  # the end is logged once
        unknown = bar.add_task("short and long runs", total=None)  # no count will follow
    lines = stream.getvalue().splitlines()
    assert [line.split(",")[0] for line in lines] == [
        "juggling: 0/4 runs (0 %)", "juggling: 4/4 runs (100 %)", "juggling: short and long runs"]
    assert unknown != task


def test_work_that_ends_short_of_its_total_logs_its_last_count():
    """A goal not reached (practice stopped by --max-runs): the log ends with the count
    reached, not the one logged an interval before; a task never counted stays silent (an
    error before any work is the only line)."""
    console, stream = _log_console()
    with LoggedProgress(console=console, title="practising", log_interval_s=3600.0) as bar:
        task = bar.add_task("hits", total=50)
        bar.add_task("never counted", total=3)
        for n in (1, 2, 4):
            bar.update(task, completed=n)
    lines = [line.split(",")[0] for line in stream.getvalue().splitlines()]
    assert lines == ["practising: 1/50 hits (2 %)", "practising: 4/50 hits (8 %)"]


def test_every_update_is_a_line_when_the_interval_has_passed():
    console, stream = _log_console()
    with LoggedProgress(console=console, log_interval_s=0.0) as bar:
        first = bar.add_task("drop test", total=2)
        second = bar.add_task("juggling", total=3)
        bar.update(first, completed=0)
        bar.update(second, completed=0)
        bar.update(first, completed=1)
        bar.update(second, completed=3)
        bar.update(first, completed=2)
    lines = [line.split(",")[0] for line in stream.getvalue().splitlines()]
    assert lines == ["drop test: 0/2 (0 %)", "juggling: 0/3 (0 %)", "drop test: 1/2 (50 %)",
                     "juggling: 3/3 (100 %)", "drop test: 2/2 (100 %)"]


def test_a_terminal_gets_the_live_bar_and_disabled_progress_prints_nothing():
    terminal = Console(file=io.StringIO(), force_terminal=True)
    assert not LoggedProgress(console=terminal).logs
    console, stream = _log_console()
    with LoggedProgress(console=console, disable=True, log_interval_s=0.0) as bar:
        assert not bar.logs
        bar.update(bar.add_task("runs", total=1), completed=1)
    assert stream.getvalue() == ""


def test_a_command_in_a_log_says_how_far_it_is_and_json_stays_clean():
    """The lines go to stderr, with or without --json: stdout holds the table or the one
    JSON object alone."""
    args = ["juggle", "--world", "ideal", "--runs", "2", "--max-hits", "3", "--jobs", "1"]
    for extra in ([], ["--json"]):
        result = CliRunner().invoke(main, [*args, *extra])
        assert result.exit_code == 0, result.output
        lines = result.stderr.splitlines()
        assert lines and all(line.startswith("juggling: ") for line in lines), lines
        assert lines[-1].startswith("juggling: 2/2 runs (100 %)")
        assert "juggling:" not in result.stdout
    json.loads(result.stdout)


def test_json_still_shows_progress_on_a_terminal_and_in_a_log(monkeypatch):
    from juggler import cli

    for terminal in (True, False):
        stream = io.StringIO()
        monkeypatch.setattr(cli, "console", Console(file=stream, force_terminal=terminal,
                                                     width=80))
        with cli.progress_bar("juggling", 2) as bar:
            bar.update(bar.add_task("runs", total=2), completed=2)
            bar.refresh()
        text = stream.getvalue()
        assert "juggling" in text and "2/2" in text, (terminal, text)
        if not terminal:
            assert text.startswith("juggling: 2/2 runs (100 %), ") and text.count("\n") == 1


def test_a_log_hears_from_a_task_that_is_slow_to_count():
    """The heartbeat: a task silent for an interval gets a line, before its first count."""
    console, stream = _log_console()
    with LoggedProgress(console=console, title="practise + evaluate",
                        log_interval_s=0.05) as bar:
        bar.add_task("sessions", total=4)
        deadline = time.monotonic() + 30.0  # a loaded machine may be slow to run the thread
        while not stream.getvalue() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert stream.getvalue().startswith("practise + evaluate: 0/4 sessions (0 %)")
    console, stream = _log_console()
    with LoggedProgress(console=console, log_interval_s=60.0) as bar:
        bar.update(bar.add_task("runs", total=1), completed=1)
    assert len(stream.getvalue().splitlines()) == 1  # quick work: its one line, no more
