"""The thesis's rule-based commands (chapter 4): position change, B-spline, speed change, and
the selection of Fig 4.18; and, for situations with several hazards, the pairwise loop that
applies and iterates them.

One idea per module:

* :mod:`.targets` — the hazards as the commands' circles (a :class:`~.targets.Problem`).
* :mod:`.grid_search` — the vectorised branch and bound over a time grid that both commands'
  searches use (the exhaustive scan's answer, bounded work).
* :mod:`.dogleg` — the dog-leg once: turn side, setup, exact test, trajectory.
* :mod:`.position` — the position change command and its planner (``thesis-position``).
* :mod:`.smooth` — its B-spline (``thesis-position-smooth``).
* The speed change command, by idea: :mod:`.speed_setup` (the exact test of candidate
  profiles and the increments), :mod:`.speed_search` (the latest start and the earliest stop),
  :mod:`.speed_proof` (the envelope proofs behind ``infeasible``, on
  :mod:`~ptcot_opt.planners.along_track`, shared with qp-speed), :mod:`.speed_command` (one
  branch and its :class:`~.speed_command.SpeedChange`) and :mod:`.speed` (the planner,
  ``thesis-speed``: options, the branches' order, the command of the pairwise loop).
* :mod:`.selection` — Fig 4.18 (``thesis``).
* :mod:`.pairwise` — the pairwise loop for situations (``formulations/pairwise.md``).
"""
