"""Every planner behind one interface (:class:`~ptcot_opt.planning.Planner`), one package each.

* :mod:`.rules` — the thesis's commands (chapter 4): the ±45° dog-leg, its B-spline, the
  speed change and their selection (Fig 4.18).
* :mod:`.qp_speed` — the optimal speed profile along the nominal path (convex QPs, Clarabel).
* :mod:`.nlp` — optimal headings or paths (CasADi: fatrop or IPOPT).
* :mod:`.scp` — the path NLP by sequential convex programming (cvxpy, Clarabel).
* :mod:`.mvp` — BlueSky's Modified Voltage Potential, called on our states.

Planners import the planning frame and the certificate, never the comparison, simulation or
command-line layers above them.
"""
