"""Tests of ``ptcot_opt.comparison``, one file per module (issue 31, item 6)."""
