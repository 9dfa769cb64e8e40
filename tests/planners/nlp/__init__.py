"""Tests of ``ptcot_opt.planners.nlp``, one file per module (issue 31, item 6)."""
