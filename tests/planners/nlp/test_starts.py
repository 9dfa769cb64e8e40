"""``planners.nlp.starts``: the mirrored dog-leg, and the side combinations bounded beyond
eight hazards."""

from __future__ import annotations

import numpy as np

from ptcot_opt import scenarios
from ptcot_opt.measures import measure
from ptcot_opt.planners.nlp.starts import mirror, thesis_dogleg


def test_side_combinations_are_bounded_beyond_eight_hazards() -> None:
    """All 2^k combinations up to MAX_COMBINATIONS (k = 8), then the rule's sides, all
    mirrored and each with one flip (2k + 2): 15 intruders in conflict once meant 32768
    composites and 77 s before the first solve, past a 10 s time limit."""
    from ptcot_opt.planners.nlp.starts import MAX_COMBINATIONS, _flip_sets

    assert MAX_COMBINATIONS == 256
    assert len(set(_flip_sets(8, "both"))) == 256
    big = _flip_sets(15, "both")
    assert len(big) == len(set(big)) == 32
    assert (False,) * 15 in big and (True,) * 15 in big
    assert _flip_sets(15, "thesis") == [(False,) * 15]
    assert _flip_sets(15, "mirror") == [(True,) * 15]


def test_mirror_is_an_involution_and_flips_the_side() -> None:
    enc = scenarios.thesis("5.1", 5)
    dog, side, source = thesis_dogleg(enc, enc.limits)
    assert source == "thesis-position" and side == 1
    m = mirror(dog, enc)
    assert measure(m, enc).side == -side
    back = mirror(m, enc)
    t = np.linspace(0, 300, 301)
    assert np.allclose(back.position(t), dog.position(t))
