"""The protocol's options: the first-hit stages with the Newton correction, the hits the
state-based polynomial is fitted to."""

from __future__ import annotations

import pytest

from juggler.experiments.parallel import Executor
from juggler.experiments.protocol import Protocol, ProtocolConfig
from juggler.world.params import load_world


def test_protocol_config_refuses_an_unknown_stage_learner() -> None:
    with pytest.raises(ValueError, match="'first_hit_learner' parameter must be one of "
                                         "constant, newton"):
        ProtocolConfig(first_hit_learner="lwr")
    with pytest.raises(ValueError, match="'state_fit_hits' parameter must be one of face, all"):
        ProtocolConfig(state_fit_hits="rim")


def test_protocol_stages_out_of_order_say_which_stage_comes_first() -> None:
    """Run alone, a stage that needs an earlier one's finding names it, before any trial
    (first_hit had run a whole iteration, then failed on a missing attribute)."""
    protocol = Protocol("lab1989", seed=0, executor=Executor(1))
    with pytest.raises(RuntimeError, match=r"needs sigma, which bounce_variability\(\) finds"):
        protocol.first_hit()
    with pytest.raises(RuntimeError, match=r"needs sigma, which bounce_variability\(\) finds"):
        protocol.second_hit()
    with pytest.raises(RuntimeError, match=r"needs first_correction, which first_hit\(\)"):
        protocol.transfer()
    assert protocol._hits == []


def test_protocol_first_hit_stage_with_newton() -> None:
    """Seed 1: the Newton correction meets the criterion in 2 iterations, the constant
    correction in 3 (measured with the full 200-drop sigma; here 40 drops)."""
    world = load_world("lab1989")
    stages = {}
    for name in ("constant", "newton"):
        protocol = Protocol(world, seed=1, executor=Executor(1), config=ProtocolConfig(
            drops=40, juggling_runs=1, max_hits=2, first_hit_learner=name))
        protocol.bounce_variability()
        stages[name] = protocol.first_hit()
    assert stages["newton"].learner == "newton" and stages["constant"].learner == "constant"
    assert stages["newton"].converged
    assert len(stages["newton"].iterations) <= len(stages["constant"].iterations)
    # ρ(I - J G) from each stage's trials: none. An iteration's trials share one aim, so two
    # or three iterations vary it along at most two directions, and J is the prior's in the
    # third (this once read 0.20 against 0.61: mostly the identity prior's answer).
    for stage in stages.values():
        assert len({it.aim for it in stage.iterations}) == len(stage.iterations) <= 3
        assert stage.rho is None
    # the first iteration is the same (aim = target); the steps differ after it
    assert stages["newton"].iterations[0] == stages["constant"].iterations[0]
    assert stages["newton"].iterations[1].aim != stages["constant"].iterations[1].aim
