"""The files of a report: what ``write_report`` puts in the output folder, and under which
names."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from juggler.experiments import paper
from juggler.experiments.outputs import write_together
from juggler.experiments.protocol import ProtocolHit, ProtocolResults
from juggler.experiments.report.figures import (
    plot_error_maps,
    plot_hits_per_run,
    plot_learning_errors,
)
from juggler.experiments.report.markdown import render_markdown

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


def write_report(results: ProtocolResults, out_dir: str | Path) -> dict[str, Path]:
    """Write report.md, its figures, results.json and hits.csv; return {name: path}.

    Parameters
    ----------
    results
        One run of the protocol (``Protocol.run``), with its hits.
    out_dir
        Output folder, created if needed; existing files of the same names are overwritten.

    Returns
    -------
    dict
        ``{name: path}`` for every file written, names from ``FILES``. The error maps are
        drawn only when at least one phase was mapped.
    """
    out = Path(out_dir)
    # Replaced together: a run interrupted while it writes leaves the folder as it was.
    return write_together(out, lambda folder: _write_report(results, folder, out))


def _write_report(results: ProtocolResults, out: Path, final: Path) -> dict[str, Path]:
    """The report's files in ``out``; ``final`` is the folder they will be in."""
    paths = {
        "results": write_results_json(results, out / FILES["results"]),
        "hits": write_hits_csv(results.hits, out / FILES["hits"]),
        "first_hit_errors": plot_learning_errors(
            results.first_hit, out / FILES["first_hit_errors"],
            title="Learning the first hit (cf. the paper's Figure 3)",
            sigma_m=results.sigma_m, paper_rows=paper.FIRST_HIT_ROWS),
        "second_hit_errors": plot_learning_errors(
            results.second_hit, out / FILES["second_hit_errors"],
            title="Learning the second hit (cf. the paper's Figure 4)",
            sigma_m=results.sigma_m),
        "hits_per_run": plot_hits_per_run(results.juggling, out / FILES["hits_per_run"]),
    }
    maps = results.error_maps
    if maps.before is not None or maps.after is not None:
        paths["error_maps"] = plot_error_maps(maps, out / FILES["error_maps"])
    figures = {name: path.name for name, path in paths.items() if path.suffix == ".png"}
    if results.beyond is not None:
        from juggler.experiments.beyond import FOLDER

        # Drawn by ``reproduce --beyond`` into the report's sub-folder, beside its curve.json.
        curve = final / FOLDER / "learning_curve.png"
        if curve.exists():
            figures["beyond_learning_curve"] = f"{FOLDER}/{curve.name}"
    report = out / FILES["report"]
    report.write_text(render_markdown(results, figures), encoding="utf-8")
    return {"report": report, **paths}


def write_results_json(results: ProtocolResults, path: str | Path) -> Path:
    """Write ``results.to_dict()`` to ``path`` as JSON with indent 2, NaN as ``null``."""
    path = Path(path)
    with path.open("w", encoding="utf-8") as f:
        json.dump(_nan_to_null(results.to_dict()), f, indent=2, allow_nan=False)
        f.write("\n")
    return path


def write_hits_csv(hits: Sequence[ProtocolHit], path: str | Path) -> Path:
    """Write one CSV line per hit (``ProtocolHit.row``), with a header; empty with no hits."""
    path = Path(path)
    rows = [h.row() for h in hits]
    with path.open("w", encoding="utf-8", newline="") as f:
        if rows:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return path


def _nan_to_null(obj: Any) -> Any:
    # A statistic of a degenerate sample (a drop test whose landings were not all seen, a fit
    # of constant errors) can be NaN, which standard JSON cannot hold.
    if isinstance(obj, dict):
        return {k: _nan_to_null(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_nan_to_null(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
