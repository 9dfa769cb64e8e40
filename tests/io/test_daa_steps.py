"""``io.daa``'s time steps (what ``ptcot bands`` reads): every step of a .daa file is the
situation propagated to it."""

from __future__ import annotations

import numpy as np
import pytest

from bands_reference import INTRUDER, OWN
from ptcot_opt import Encounter, ScenarioError
from ptcot_opt.io.daa import daa_time_steps, dump_daa


def test_daa_time_steps_are_the_propagated_states(tmp_path):
    acc = INTRUDER.replace(acceleration=(0.2, 0.1))
    enc = Encounter(OWN, acc, 300)
    dump_daa(enc, path=tmp_path / "a.daa", steps=4, dt=7.5)
    steps = daa_time_steps(tmp_path / "a.daa", radius=1000.0, horizon=200.0)
    assert [t for t, _ in steps] == [0.0, 7.5, 15.0, 22.5]
    for t, sit in steps:
        p, v = acc.state_at(t)
        assert np.allclose(sit.intruders[0].position, p) and np.allclose(
            sit.intruders[0].velocity, v
        )
        assert sit.horizon == 200.0 and sit.name == f"a@{t:g}"
    with pytest.raises(ScenarioError, match="radius"):
        daa_time_steps(tmp_path / "a.daa", radius=-1.0)
