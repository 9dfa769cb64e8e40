"""One adapter per numerical backend, each owning the map of its statuses into
:class:`~ptcot_opt.planning.Status` (an unknown status is a solver error)."""
