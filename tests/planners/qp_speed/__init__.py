"""Tests of ``ptcot_opt.planners.qp_speed``, one file per module (issue 31, item 6)."""
