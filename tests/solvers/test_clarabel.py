"""The Clarabel adapter: its status map, its failures as statuses, the Farkas check."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sparse

from ptcot_opt import Status
from ptcot_opt.solvers import clarabel as backend


def test_status_table_covers_every_clarabel_status() -> None:
    clarabel = pytest.importorskip("clarabel")
    names = [n for n in dir(clarabel.SolverStatus) if n[0].isupper()]
    assert set(names) <= set(backend.STATUS)
    assert backend.map_status("Solved") is Status.OPTIMAL
    assert backend.map_status("AlmostSolved") is Status.FEASIBLE
    assert backend.map_status("PrimalInfeasible") is Status.INFEASIBLE
    assert backend.map_status("SomethingNew") is Status.SOLVER_ERROR


def test_farkas_certificates_are_checked() -> None:
    # x in [-1, 1] with x <= -2 is empty (z = 1 proves it); with x <= 2 it is not
    A = sparse.csc_matrix(np.array([[1.0]]))
    box = np.ones(1)
    assert backend.farkas_holds(A, np.array([-2.0]), 0, np.array([1.0]), box)
    assert not backend.farkas_holds(A, np.array([2.0]), 0, np.array([1.0]), box)
    assert not backend.farkas_holds(A, np.array([-2.0]), 0, np.array([-1.0]), box)  # clipped
    assert not backend.farkas_holds(A, np.array([-0.5]), 0, np.array([1.0]), box)  # x = -1 works
    assert not backend.farkas_holds(A, np.array([-2.0]), 0, None, box)


def _box_qp(ub: float):
    """min x^2 + x s.t. x <= ub (one variable, one inequality)."""
    P = sparse.csc_matrix(np.array([[2.0]]))
    q = np.array([1.0])
    A = sparse.csc_matrix(np.array([[1.0]]))
    return P, q, A, np.array([ub])


def test_solve_reports_status_times_and_solution() -> None:
    pytest.importorskip("clarabel")
    res = backend.solve(*_box_qp(10.0), n_zero=0)
    assert res.raw == "Solved" and res.status is Status.OPTIMAL
    assert res.x is not None and res.x[0] == pytest.approx(-0.5, abs=1e-7)
    assert res.attempts == 1 and res.iterations >= 1
    assert res.setup_time >= 0.0 and res.solve_time >= 0.0


def test_a_setup_failure_is_a_solver_error(monkeypatch) -> None:
    clarabel = pytest.importorskip("clarabel")

    def boom(*args, **kwargs):
        raise RuntimeError("backend exploded")

    monkeypatch.setattr(clarabel, "DefaultSolver", boom)
    res = backend.solve(*_box_qp(1.0), n_zero=0)
    assert res.status is Status.SOLVER_ERROR and "backend exploded" in res.raw
    assert res.x is None
