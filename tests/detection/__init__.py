"""Tests of ``ptcot_opt.detection``, one file per module (issue 31, item 6)."""
