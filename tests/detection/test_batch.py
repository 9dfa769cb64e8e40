"""``detection.batch``: ``detect_batch`` against the scalar detection, ``detect_all`` against
brute force, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import ScenarioError, detect_all, detect_batch, scenarios


def test_batch_matches_scalar_on_thesis() -> None:
    encs = scenarios.thesis_suite(("3.2", "3.4", "5.1", "5.5"))
    pa = [e.own.position for e in encs]
    va = [e.own.velocity for e in encs]
    pb = [e.intruder.position for e in encs]
    vb = [e.intruder.velocity for e in encs]
    ra = [e.own.radius for e in encs]
    rb = [e.intruder.radius for e in encs]
    b = detect_batch(pa, va, pb, vb, ra, rb, 300)
    for k, e in enumerate(encs):
        c = e.conflict()
        assert b.conflict[k] == c.conflict
        assert b.min_separation[k] == pytest.approx(c.min_separation, abs=1e-6)
        if c.conflict:
            assert (b.t_in[k], b.t_out[k]) == pytest.approx(c.intervals[0], rel=1e-12)
        else:
            assert math.isnan(b.t_in[k])


def test_batch_bad_shapes_and_radii() -> None:
    z = np.zeros((3, 2))
    with pytest.raises(ScenarioError, match="vb"):
        detect_batch(z, z, z, np.zeros((2, 2)), 1, 1, 10)
    with pytest.raises(ScenarioError, match="ra"):
        detect_batch(z, z, z, z, [1, -1, 1], 1, 10)
    with pytest.raises(ScenarioError, match="pa"):
        detect_batch(np.full((3, 2), np.nan), z, z, z, 1, 1, 10)
    with pytest.raises(ScenarioError, match="horizon"):
        detect_batch(z, z, z, z, 1, 1, -1)


def test_detect_all_against_brute_force() -> None:
    rng = np.random.default_rng(7)
    n = 120
    pos = rng.uniform(0, 30_000, (n, 2))
    hd = rng.uniform(-np.pi, np.pi, n)
    sp = rng.uniform(20, 250, n)
    vel = np.stack([sp * np.cos(hd), sp * np.sin(hd)], axis=1)
    acc = rng.normal(0, 0.5, (n, 2))
    r = rng.uniform(300, 1500, n)
    for accel in (None, acc):
        res = detect_all(pos, vel, r, 200, accelerations=accel, chunk=257)
        ii, jj = np.triu_indices(n, 1)
        b = detect_batch(
            pos[ii],
            vel[ii],
            pos[jj],
            vel[jj],
            r[ii],
            r[jj],
            200,
            None if accel is None else accel[ii],
            None if accel is None else accel[jj],
        )
        want = set(zip(ii[b.conflict].tolist(), jj[b.conflict].tolist(), strict=True))
        assert res.pairs == want
        assert np.all(res.i < res.j)
        k = np.flatnonzero(b.conflict)
        np.testing.assert_allclose(res.t_in, b.t_in[k])
        np.testing.assert_allclose(res.t_out, b.t_out[k])


def test_detect_all_empty_and_bad() -> None:
    res = detect_all(np.zeros((1, 2)), np.zeros((1, 2)), [1.0], 10)
    assert len(res) == 0
    with pytest.raises(ScenarioError, match="radii"):
        detect_all(np.zeros((2, 2)), np.zeros((2, 2)), [1.0, 0.0], 10)


def test_batch_inputs_take_numbers_only() -> None:
    from ptcot_opt import ScenarioError, detect_batch

    with pytest.raises(ScenarioError, match="ra: expected numbers"):
        detect_batch([[0, 0]], [[1, 0]], [[10, 0]], [[-1, 0]], "5", 5, 100)
    with pytest.raises(ScenarioError, match="horizon: expected numbers"):
        detect_batch([[0, 0]], [[1, 0]], [[10, 0]], [[-1, 0]], 5, 5, "100")
