"""Tests of ``ptcot_opt.peers``, one file per module (issue 31, item 6)."""
