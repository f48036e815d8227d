"""Smoke test of ``juggler reproduce`` with a tiny budget: every output, the results shape."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from juggler.cli import main


def test_reproduce_small_budget_writes_every_output(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reproduce", "--world", "lab1989", "--seed", "1",
                                       "--drops", "10", "--runs", "2", "--max-hits", "4",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("report.md", "results.json", "hits.csv", "first_hit_errors.png",
                 "second_hit_errors.png", "error_maps.png", "hits_per_run.png"):
        assert (out / name).is_file(), name
    results = json.loads((out / "results.json").read_text())
    assert set(results["juggling"]) == {"none", "constant", "state_based"}
    for condition in results["juggling"].values():
        assert len(condition["hits"]) == 2
        assert all(0 <= h <= 4 for h in condition["hits"])
    assert len(results["bounce_variability"]["landing_std_m"]) == 2
    first = results["first_hit"]["iterations"][0]
    assert first["aim"] == [0.0, 0.0, 1.0]
    assert first["error"] == [r - t for r, t in zip(first["result"], [0.0, 0.0, 1.0],
                                                    strict=True)]
    assert results["state_model"]["terms"] == ["1", "x", "y", "xy", "x2", "y2"]
    assert set(results["state_model"]["r2"]) == {"x", "y", "z"}
    rows = (out / "hits.csv").read_text().splitlines()
    assert rows[0].startswith("condition,run,hit")
    assert len(rows) > 1 + 2


def test_reproduce_rejects_impossible_options() -> None:
    result = CliRunner().invoke(main, ["reproduce", "--world", "lab3000"])
    assert result.exit_code == 2
    assert "unknown world" in result.output
