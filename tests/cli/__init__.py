"""Tests of ``ptcot_opt.cli``, one file per module (issue 31, item 6)."""
