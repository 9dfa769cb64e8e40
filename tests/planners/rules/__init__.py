"""Tests of ``ptcot_opt.planners.rules``, one file per module (issue 31, item 6)."""
