"""The thesis's rule-based commands (chapter 4): position change, B-spline, speed change, and
the selection of Fig 4.18; the dog-leg once (:mod:`.dogleg`); and, for situations with several
hazards, the pairwise loop that applies and iterates them (:mod:`.pairwise`, on the hazards as
the commands' circles, :mod:`.targets`)."""
