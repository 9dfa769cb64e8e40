"""Tests of ``ptcot_opt.sim``, one file per module (issue 31, item 6)."""
