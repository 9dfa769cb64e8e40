"""``detection.polynomial``: the PTCOT quartic's coefficients, against the thesis's and by
sampling."""

from __future__ import annotations

import numpy as np
import pytest

from ptcot_opt import Aircraft
from ptcot_opt.detection import ptcot_coefficients, thesis_coefficients


def test_thesis_coefficients_b_to_e_match_and_a_is_four_times_too_large() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        u = Aircraft(rng.normal(0, 1e4, 2), rng.normal(0, 100, 2), 500, rng.normal(0, 2, 2))
        t = Aircraft(rng.normal(0, 1e4, 2), rng.normal(0, 100, 2), 700, rng.normal(0, 2, 2))
        ours = ptcot_coefficients(u, t)
        theirs = thesis_coefficients(u, t)
        np.testing.assert_allclose(ours[1:], theirs[1:], rtol=1e-12, atol=1e-6)
        assert theirs[0] == pytest.approx(4.0 * ours[0], rel=1e-12)


def test_quartic_coefficient_is_the_true_one_by_sampling() -> None:
    u = Aircraft((0, 0), (10, -3), 1, acceleration=(1.5, -0.5))
    t = Aircraft((100, 40), (-2, 5), 1, acceleration=(-0.3, 0.7))
    A, B, C, D, E = ptcot_coefficients(u, t)
    for tt in (0.0, 3.7, 12.0, 50.0):
        d = u.state_at(tt)[0] - t.state_at(tt)[0]
        assert d @ d == pytest.approx(A * tt**4 + B * tt**3 + C * tt**2 + D * tt + E, rel=1e-12)
