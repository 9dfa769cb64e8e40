"""Tests of ``ptcot_opt.solvers``, one file per module (issue 31, item 6)."""
