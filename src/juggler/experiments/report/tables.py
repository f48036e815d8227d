"""Markdown tables and the numbers in them, formatted one way for every section of the report.

A value that is not there (a number the paper does not give, a condition that was not run, a
non-finite statistic) is shown as ``DASH``.
"""

from __future__ import annotations

from collections.abc import Sequence

from juggler.experiments.results import DASH, RunLengthStats, interval_text


def integer(value: int | None) -> str:
    """A count, ``DASH`` for None (the paper does not say)."""
    return DASH if value is None else str(value)


def ratio(numerator: float | None, denominator: float | None) -> float | None:
    """``numerator / denominator``, None if either is missing or the denominator is zero."""
    if numerator is None or denominator is None or denominator == 0:
        return None
    return numerator / denominator


def run_lengths(stats: RunLengthStats) -> str:
    """Hits per run in one cell: the mean with its 95 % confidence interval, the median and
    how many runs reached the cap (their true lengths are longer, so the mean is a lower
    bound), e.g. ``82.90 (95 % CI 78.10-87.40), median 100, 12 of 20 capped at 100``."""
    ci = interval_text(stats.ci95, stats.runs, prefix="95 % CI ")
    return (f"{stats.mean:.2f}{ci}, median {stats.median_text}, "
            f"{stats.capped_runs} of {stats.runs} capped at {stats.max_hits}")


def duration(seconds: float) -> str:
    """A run time as ``12.3 s``, ``12 min 34 s`` or ``1 h 02 min 03 s``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min {sec:02d} s"


def table(header: Sequence[str], rows: Sequence[Sequence[str]], align: str | None = None
          ) -> list[str]:
    """The lines of a GitHub Markdown table; ``align`` has one of ``l``, ``r``, ``c`` per
    column (default: all left)."""
    align = align or "l" * len(header)
    marks = {"l": "---", "r": "--:", "c": ":-:"}
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "|" + "|".join(marks[a] for a in align) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def _cell(text: str) -> str:
    # A "|" inside a cell would end it, a newline the whole row.
    return text.replace("|", "\\|").replace("\n", " ")
