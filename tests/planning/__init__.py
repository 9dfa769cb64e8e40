"""Tests of ``ptcot_opt.planning``, one file per module (issue 31, item 6)."""
