"""The report writer of ``juggler reproduce``: files, tables, figures, robustness."""

from __future__ import annotations

import copy
import csv
import json
import math

import numpy as np
import pytest

from juggler.experiments import paper
from juggler.experiments.report import FILES, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _map(rng: np.random.Generator, scale: float, empty: tuple[int, int] | None = None):
    grid = np.round(rng.normal(0.0, scale, (4, 4)), 4).tolist()
    if empty is not None:
        grid[empty[0]][empty[1]] = None
    return grid


def _phase(rng: np.random.Generator, scale: float) -> dict:
    count = rng.integers(1, 20, (4, 4))
    count[3, 0] = 0
    return {"x": _map(rng, scale, (3, 0)), "y": _map(rng, 2 * scale, (3, 0)),
            "z": _map(rng, scale, (3, 0)), "count": count.tolist()}


def make_results() -> dict:
    rng = np.random.default_rng(1989)
    return {
        "world": "lab1989",
        "seed": 7,
        "juggler_version": "0.1.0",
        "elapsed_s": 754.3,
        "bounce_variability": {"drops": 200, "landing_std_m": [0.0712, 0.0658],
                               "apex_std_m": 0.0113},
        "first_hit": {
            "iterations": [
                {"aim": [0.0, 0.0, 1.0], "result": [-0.241, 0.437, 1.198],
                 "error": [-0.241, 0.437, 0.198], "trials": 5},
                {"aim": [0.241, -0.437, 0.802], "result": [0.132, -0.218, 1.104],
                 "error": [0.132, -0.218, 0.104], "trials": 5},
                {"aim": [0.109, -0.219, 0.698], "result": [-0.018, -0.061, 1.004],
                 "error": [-0.018, -0.061, 0.004], "trials": 5},
            ],
            "learned_aim": [0.127, -0.158, 0.694],
            "converged": True,
        },
        "second_hit": {
            "iterations": [
                {"aim": [0.127, -0.158, 0.694], "result": [-0.081, 0.052, 1.163],
                 "error": [-0.081, 0.052, 0.163], "trials": 1},
                {"aim": [0.208, -0.21, 0.531], "result": [0.044, -0.03, 0.95],
                 "error": [0.044, -0.03, -0.05], "trials": 1},
                {"aim": [0.164, -0.18, 0.581], "result": [0.011, 0.02, 1.006],
                 "error": [0.011, 0.02, 0.006], "trials": 3},
            ],
            "learned_aim": [0.061, -0.118, 0.836],
            "converged": False,
        },
        "juggling": {
            "none": {"hits": [1, 2, 4, 2, 1, 3], "mean": 2.1666, "min": 1, "max": 4},
            "constant": {"hits": [3, 8, 23, 5, 9, 4], "mean": 8.6667, "min": 3, "max": 23},
            "state_based": {"hits": [7, 21, 70, 15, 12, 30], "mean": 25.8333, "min": 7,
                            "max": 70},
        },
        "state_model": {
            "terms": ["1", "x", "y", "xy", "x2", "y2"],
            "coefficients": {"x": [-0.0812, 0.041, -0.391, -0.701, 1.2, -0.55],
                             "y": [0.1011, 0.2, -0.98, -1.7, 0.05, 7.1],
                             "z": [0.2104, -0.5, 0.2, -1.6, -2.2, -2.9]},
            "r2": {"x": 0.2712, "y": 0.5534, "z": 0.8121},
            "n_samples": 52,
        },
        "error_maps": {"before": _phase(rng, 0.1), "after": _phase(rng, 0.02),
                       "edges_m": [-0.25, -0.125, 0.0, 0.125, 0.25]},
        "checks": [
            {"name": "first hit learned", "target": "error < 1σ in ≤ 6 iterations",
             "measured": "3 iterations", "passed": True},
            {"name": "state-based beats constant", "target": "mean ratio ≥ 1.5",
             "measured": "2.98", "passed": True},
            {"name": "second hit converges", "target": "error < 1σ | 9 iterations",
             "measured": "not within 1σ", "passed": False},
        ],
        "other_seeds": [
            {"seed": 8, "first_hit_error": [-0.21, 0.25, 0.12], "first_hit_iterations": 4,
             "none_mean": 1.9, "constant_mean": 7.5, "state_based_mean": 19.0,
             "state_r2": [0.1, 0.55, 0.9], "checks_passed": 6, "checks": 7,
             "failed_checks": ["constant at least 2x none"]},
        ],
    }


def make_hit_rows() -> list[dict]:
    return [{"condition": "constant", "run": r, "hit": h, "x_m": 0.01 * h, "y_m": -0.02 * r,
             "error_z_m": 0.005 * (h - r)} for r in range(3) for h in range(4)]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    results = make_results()
    paths = write_report(results, make_hit_rows(), out)
    return results, paths, (out / "report.md").read_text(encoding="utf-8")


def _section(text: str, start: str, end: str | None = None) -> str:
    i = text.index(start)
    j = text.index(end, i) if end else len(text)
    return text[i:j]


def test_all_files_exist_and_pngs_are_valid(written):
    _, paths, _ = written
    assert set(paths) == set(FILES)
    for name, path in paths.items():
        assert path.name == FILES[name]
        assert path.is_file() and path.stat().st_size > 0
        if path.suffix == ".png":
            data = path.read_bytes()
            assert data.startswith(PNG_SIGNATURE)
            assert len(data) > 10_000


def test_report_header_and_figure_links(written):
    _, _, text = written
    head = text[: text.index("## Checks")]
    assert "`lab1989`" in head and "| 7 |" in head and "0.1.0" in head
    assert "12 min 34 s" in head
    for name in ("first_hit_errors", "second_hit_errors", "error_maps", "hits_per_run"):
        assert f"]({FILES[name]})" in text


def test_report_checks_marked(written):
    _, _, text = written
    checks = _section(text, "## Checks", "## 1.")
    assert "| ✓ | first hit learned | error < 1σ in ≤ 6 iterations | 3 iterations |" in checks
    assert "| ✗ | second hit converges | error < 1σ \\| 9 iterations |" in checks
    assert "**2 of 3 checks passed.**" in checks


def test_report_bounce_table(written):
    _, _, text = written
    bounce = _section(text, "## 1.", "## 2.")
    assert "| σx, next landing x (m) | 0.071 | 0.07 | 1.02 |" in bounce
    assert "| σy, next landing y (m) | 0.066 | 0.07 |" in bounce
    assert "| σz, bounce apex z (m) | 0.011 | 0.01 |" in bounce
    assert "200 drops" in bounce


def test_report_first_hit_tables(written):
    _, _, text = written
    first = _section(text, "## 2.", "## 3.")
    # This run's rows.
    assert ("| 1 | 5 | (0.000, 0.000, 1.000) | (-0.241, 0.437, 1.198) | "
            "(-0.241, 0.437, 0.198) | no (x, y, z) |") in first
    assert "| 3 | 5 | (0.109, -0.219, 0.698) | (-0.018, -0.061, 1.004) |" in first
    # The paper's Figure 2 rows.
    for i, row in enumerate(paper.FIRST_HIT_ROWS, start=1):
        aim = "(" + ", ".join(f"{v:.2f}" for v in row.aim) + ")"
        err = "(" + ", ".join(f"{v:.2f}" for v in row.error) + ")"
        assert f"| {i} | {aim} |" in first and err in first
    assert "| learned aim (m) | (0.127, -0.158, 0.694) | (0.13, -0.16, 0.67) |" in first
    assert "| iterations | 3 | 4 |" in first


def test_report_second_hit_table(written):
    _, _, text = written
    second = _section(text, "## 3.", "## 4.")
    assert "| start aim (m) | (0.127, -0.158, 0.694) | (0.13, -0.16, 0.67) |" in second
    assert "| final aim (m) | (0.061, -0.118, 0.836) | (0.06, -0.12, 0.84) |" in second
    assert "| iterations | 3 | ~9 |" in second
    assert "| 3 | 3 | (0.164, -0.180, 0.581) |" in second
    assert "| converged (every error component < 1σ) | no | yes |" in second


def test_report_juggling_table(written):
    _, _, text = written
    jug = _section(text, "## 4.", "## 5.")
    assert "| no learning | 6 | 2.17 | 1 | 4 | – | ~2 | – | 4 |" in jug
    assert "| constant correction | 6 | 8.67 | 3 | 23 | 20 | 8 | 3 | 23 |" in jug
    assert "| state-based polynomial | 6 | 25.83 | 7 | 70 | – | 21 | 7 | 70 |" in jug
    assert ("| 7 (this run) | (-0.24, 0.44, 0.20) | 3 | 2.17 | 8.67 | 25.83 | 0.27, 0.55, 0.81 "
            "| 2 of 3 (failed: second hit converges) |") in jug
    assert ("| 8 | (-0.21, 0.25, 0.12) | 4 | 1.90 | 7.50 | 19.00 | 0.10, 0.55, 0.90 "
            "| 6 of 7 (failed: constant at least 2x none) |") in jug


def test_report_state_model_table(written):
    _, _, text = written
    model = _section(text, "## 5.", "## 6.")
    assert ("| Δaim_x | paper | -0.089 | 0.037 | -0.426 | -0.772 | 1.385 | -0.603 | 0.24 |"
            in model)
    assert "| Δaim_y | paper | 0.092 | 0.188 | -1.020 | -1.812 | 0.037 | 7.517 | 0.60 |" in model
    assert ("| Δaim_z | paper | 0.196 | -0.534 | 0.212 | -1.648 | -2.344 | -2.886 | 0.76 |"
            in model)
    assert ("| Δaim_x | this run | -0.081 | 0.041 | -0.391 | -0.701 | 1.200 | -0.550 | 0.27 |"
            in model)
    assert "Fitted to 52 hits (the paper: 160)" in model


def test_report_error_map_summary(written):
    results, _, text = written
    maps = _section(text, "## 6.")
    before = np.array(results["error_maps"]["before"]["x"], dtype=float)
    count = np.array(results["error_maps"]["before"]["count"], dtype=float)
    ok = np.isfinite(before)
    expected = np.average(np.abs(before[ok]), weights=count[ok])
    assert f"| x | {expected:.3f} |" in maps
    assert f"| hits mapped | {int(count.sum())} |" in maps


def test_results_json_round_trips(written):
    results, paths, _ = written
    assert json.loads(paths["results"].read_text(encoding="utf-8")) == results


def test_hits_csv_header_and_rows(written):
    _, paths, _ = written
    rows = make_hit_rows()
    with paths["hits"].open(newline="", encoding="utf-8") as f:
        table = list(csv.reader(f))
    assert table[0] == list(rows[0])
    assert len(table) == 1 + len(rows)
    assert table[1] == [str(v) for v in rows[0].values()]


def test_partial_results_still_write(tmp_path):
    results = make_results()
    del results["juggling"]["constant"]
    results["other_seeds"] = []
    results["checks"] = []
    before = results["error_maps"]["before"]
    before["x"][0][0] = math.nan
    before["y"] = [[None] * 4 for _ in range(4)]  # a whole component empty
    del results["error_maps"]["after"]
    given = copy.deepcopy(results)
    paths = write_report(results, [], tmp_path)
    assert results["juggling"].keys() == given["juggling"].keys()  # input left alone
    text = paths["report"].read_text(encoding="utf-8")
    assert "| constant correction | not run |" in text
    assert "No checks were recorded" in text
    assert paths["error_maps"].read_bytes().startswith(PNG_SIGNATURE)
    assert paths["hits"].read_text(encoding="utf-8") == ""
    loaded = json.loads(paths["results"].read_text(encoding="utf-8"))
    assert loaded["error_maps"]["before"]["x"][0][0] is None  # NaN written as null


def test_missing_sections_are_reported_not_run(tmp_path):
    results = {"world": "ideal", "seed": 0, "juggler_version": "0.1.0", "elapsed_s": 3.2,
               "juggling": {"none": {"hits": [1, 2], "mean": 1.5, "min": 1, "max": 2}},
               "checks": []}
    paths = write_report(results, make_hit_rows()[:2], tmp_path)
    assert set(paths) == {"report", "results", "hits", "hits_per_run"}
    text = paths["report"].read_text(encoding="utf-8")
    assert "The drop test was not run." in text
    assert "The first-hit learning was not run." in text
    assert "The error maps were not measured" in text
    assert "| Δaim_z | paper |" in text  # the paper's numbers are always shown
    assert "3.2 s" in text
