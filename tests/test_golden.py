"""Golden plans on the thesis suite: the package's rearrangements must reproduce them.

``tests/golden/thesis_plans.json`` was written by ``tests/golden/make_golden.py`` after the
hardening of issue 11, before the rearrangement of issue 12. The rule-based methods and
qp-speed must give the same trajectories to 1e-9 m; the NLPs and SCP the same status, the
objective within 1e-6 relative and positions within 1e-3 m (they depend on the solver's
floating-point path). Regenerate the file only for a deliberate change of behaviour, and say
so in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ptcot_opt import Trajectory, avoid, scenarios

GOLDEN = json.loads((Path(__file__).parent / "golden" / "thesis_plans.json").read_text())
EXACT = {"thesis-position", "thesis-position-smooth", "thesis-speed", "thesis", "qp-speed"}
CASES = {e.name: e for e in scenarios.thesis_suite()}


def _positions(t: list, p: list, v: list, a: list, times: np.ndarray) -> np.ndarray:
    tt = np.array([np.inf if x == "inf" else x for x in t], dtype=float)
    return Trajectory(tt, np.array(p), np.array(v), np.array(a)).position(times)


@pytest.mark.parametrize("key", sorted(GOLDEN))
def test_plan_matches_the_golden_record(key: str) -> None:
    case, method = key.split("|")
    enc = CASES[case]
    ref = GOLDEN[key]
    plan = avoid(enc, method)
    assert str(plan.status) == ref["status"]
    times = np.unique(
        np.concatenate(
            [np.linspace(0.0, enc.horizon, 601)]
            + [np.array([x for x in ref["t"] if x != "inf" and x <= enc.horizon], dtype=float)]
        )
    )
    want = _positions(ref["t"], ref["p"], ref["v"], ref["a"], times)
    got = plan.trajectory.position(times)
    gap = float(np.abs(got - want).max())
    if method in EXACT:
        assert gap <= 1e-9, f"{key}: positions moved by {gap:.3g} m"
        if ref["objective"] is not None:
            assert plan.objective == pytest.approx(ref["objective"], rel=1e-12, abs=1e-12)
    else:
        assert gap <= 1e-3, f"{key}: positions moved by {gap:.3g} m"
        assert plan.objective == pytest.approx(ref["objective"], rel=1e-6)
