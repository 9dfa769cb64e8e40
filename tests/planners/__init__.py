"""Tests of ``ptcot_opt.planners``, one file per module (issue 31, item 6)."""
