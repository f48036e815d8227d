"""Seeds: the same seed gives the same numbers, another seed others; the ideal world has none."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from juggler.cli import main
from juggler.world.params import BUILTIN_WORLDS

DROP_5 = ["drop", "--world", "lab1989", "--drops", "5", "--json"]


def _drop_json(*args: str) -> dict:
    result = CliRunner().invoke(main, list(args))
    assert result.exit_code == 0, (result.output, result.exception)
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def seed3() -> dict:
    return _drop_json(*DROP_5, "--seed", "3")


def test_determinism_same_seed_same_json(seed3: dict) -> None:
    """Two runs with seed 3, one of them in a fresh process, print identical JSON."""
    assert _drop_json(*DROP_5, "--seed", "3") == seed3
    proc = subprocess.run([sys.executable, "-m", "juggler.cli", *DROP_5, "--seed", "3"],
                          capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(proc.stdout) == seed3


def test_determinism_other_seed_other_numbers(seed3: dict) -> None:
    other = _drop_json(*DROP_5, "--seed", "4")
    assert other["seed"] == 4
    for key in ("landing_mean_m", "landing_std_m", "apex_mean_m", "apex_std_m",
                "restitution_mean", "restitution_std"):
        assert other[key] != seed3[key], key
    assert seed3["landing_std_m"][0] > 0.01  # lab1989 is noisy: the comparison means something


def test_determinism_ideal_every_drop_the_same() -> None:
    """No noise in the ideal world: every drop lands and rises alike."""
    summary = _drop_json("drop", "--world", "ideal", "--drops", "5", "--seed", "3", "--json")
    sx, sy = summary["landing_std_m"]
    assert max(sx, sy, summary["apex_std_m"], summary["restitution_std"]) < 1e-6
    assert summary["apex_mean_m"] > 0.5  # it did bounce


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_determinism_closed_loop_every_builtin_world(world: str) -> None:
    """Juggling (robot, learner and referee in the loop) with the same seed prints the same
    JSON, in this process and in a fresh one, in every built-in world; another seed differs
    where the world has noise, and in ideal (no noise) gives the same numbers."""
    args = ["juggle", "--world", world, "--runs", "2", "--max-hits", "4",
            "--learner", "constant", "--learn", "--json"]
    first = _drop_json(*args, "--seed", "3")
    assert _drop_json(*args, "--seed", "3") == first
    proc = subprocess.run([sys.executable, "-m", "juggler.cli", *args, "--seed", "3"],
                          capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(proc.stdout) == first
    other = _drop_json(*args, "--seed", "4")
    if world != "ideal":
        assert other["runs"] != first["runs"]
    else:  # no random term in ideal: the seed draws nothing, so every number but it is equal
        assert other["seed"] == 4 and first["seed"] == 3
        assert {k: v for k, v in other.items() if k != "seed"} == {
            k: v for k, v in first.items() if k != "seed"}


def test_reset_leaves_the_callers_seed_as_it_was() -> None:
    """A seed object reset from twice gives the same run both times, and is unchanged: the
    lab draws from the children a first spawn would give, not from spawn itself."""
    import numpy as np

    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    lab = Lab(load_world("lab1989"))
    seed = np.random.SeedSequence(5).spawn(1)[0]
    states = []
    for _ in range(2):
        lab.reset(seed)
        lab.run_ticks(40)
        states.append((lab.physics.data.qpos.copy(), lab.take_delivered()))
    assert seed.n_children_spawned == 0
    np.testing.assert_array_equal(states[0][0], states[1][0])
    assert [f.image.tobytes() for f in states[0][1]] == [f.image.tobytes() for f in states[1][1]]
    fresh = Lab(load_world("lab1989"))
    fresh.reset(np.random.SeedSequence(5).spawn(1)[0])
    fresh.run_ticks(40)
    np.testing.assert_array_equal(fresh.physics.data.qpos, states[0][0])


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_lab_juggles_on_its_own_data(how: str) -> None:
    """The lab's hot paths read MuJoCo through views made once; a copy (a Gymnasium
    environment's deepcopy, a pickle to a worker) must bind its own, not keep arrays that
    stopped following its data. Both labs, from the same state, tick on to the same numbers,
    and each one's queries answer for its own ball."""
    import copy
    import pickle

    import numpy as np

    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    lab = Lab(load_world("workshop"))  # shaped: bumps and a speed-dependent restitution
    lab.reset(5)
    lab.run_ticks(500, cameras=False)  # the ball falls towards the still paddle
    twin = copy.deepcopy(lab) if how == "deepcopy" else pickle.loads(pickle.dumps(lab))
    for each in (lab, twin):
        each.run_ticks(400, cameras=False)  # through the bounce
    assert lab.impacts.log.impacts and len(twin.impacts.log.impacts) == len(
        lab.impacts.log.impacts)
    a, b = lab.physics, twin.physics
    assert np.array_equal(a.ball_state()[0], b.ball_state()[0])
    assert a.ball_gap_m() == b.ball_gap_m()
    assert np.array_equal(b.ball_state()[0], b.data.qpos[b.ball_qpos:b.ball_qpos + 3])
    assert np.array_equal(twin.model.geom_quat, lab.model.geom_quat)
    twin.run_ticks(50, cameras=False)  # the twin moves on alone: only its answers change
    assert not np.array_equal(b.ball_state()[0], a.ball_state()[0])
    assert np.array_equal(b.ball_state()[0], b.data.qpos[b.ball_qpos:b.ball_qpos + 3])
    assert np.array_equal(b.paddle_pose()[0], twin.data.xpos[b.paddle_body])
