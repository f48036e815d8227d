"""The drop test on lab1989: the paper's bounce variability (sigma_x = sigma_y = 0.07 m,
sigma_z = 0.01 m for a 1.5 m drop)."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.experiments.drop import drop_test
from juggler.world.params import load_world


def test_drop_lab1989_spread_matches_paper() -> None:
    """60 drops, seed 0: landing std in x and y within 0.05-0.09 m, apex std within
    0.005-0.016 m. These bands are wider than lab1989's 200-drop calibration targets because the
    standard deviation of 60 samples itself scatters by about 1/sqrt(2 * 59) = 9 % (one
    sigma), so 0.06-0.08 would fail on unlucky seeds. Measured: 0.0700, 0.0646, 0.0094 m.
    """
    result = drop_test(load_world("lab1989"), drops=60, seed=0)
    s = result.summary()
    sx, sy = s["landing_std_m"]
    assert 0.05 <= sx <= 0.09
    assert 0.05 <= sy <= 0.09
    assert 0.005 <= s["apex_std_m"] <= 0.016
    # the bounce itself: restitution near lab1989's 0.80 (the 70 g ball, friction, tilt)
    assert s["restitution_mean"] == pytest.approx(0.80, abs=0.02)
    assert np.all(np.isfinite(result.landing_m)) and result.landing_m.shape == (60, 2)


@pytest.mark.slow
def test_drop_lab1989_spread_matches_paper_200_drops() -> None:
    """lab1989's calibration targets on 200 drops, seed 0: the paper's bounce variability
    (docs/DESIGN.md section 4: 0.07 m in x and y, 0.01 m in z) within about 15 %: sx, sy in
    0.06-0.08 m, sz in 0.007-0.013 m."""
    s = drop_test(load_world("lab1989"), drops=200, seed=0).summary()
    sx, sy = s["landing_std_m"]
    assert 0.06 <= sx <= 0.08
    assert 0.06 <= sy <= 0.08
    assert 0.007 <= s["apex_std_m"] <= 0.013
