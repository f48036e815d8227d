"""The README's Python examples run as written: the Gymnasium environment with a learner as its
policy, the juggling runs, and an episode driven hit by hit. (The README's own learner,
``my_learner.py``, is run from the command line by ``test_cli_platform``.)"""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_examples() -> list[str]:
    """The README's ```python blocks other than ``my_learner.py``, in the README's order: each
    may use the names an earlier one defined, as a reader running them in turn would."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    return [b for b in blocks if not b.startswith("# my_learner.py")]


def test_readme_python_examples_run_in_turn(capsys) -> None:
    examples = _python_examples()
    assert len(examples) >= 4, "the README lost its Python examples"
    names: dict = {"__name__": "readme_example"}
    for code in examples:
        exec(compile(code, "README.md", "exec"), names)  # noqa: S102 - the README's own code
    # The Gymnasium example's episode ran to its end, with the policy acting on every step.
    assert names["terminated"] or names["truncated"]
    assert "ground_truth" in names["info"]  # there for evaluation; the policy never reads it
    # The juggling example printed one line per learner, five runs each.
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(" [")[0] for line in printed[:2]] == [
        "NoLearner", "ConstantCorrectionLearner"]
    assert len(names["runs"]) == 5
    # The hit-by-hit episode ended within its cap and printed its hit count.
    result = names["episode"].result()
    assert 0 <= result.hits <= 20
    assert printed[2] == str(result.hits)
