"""Tests of ``ptcot_opt.conflict_bands``, one file per module (issue 31, item 6)."""
