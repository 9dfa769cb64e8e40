"""``CDMETHOD PTCOT``: BlueSky's conflict detection replaced by the exact PTCOT test with
accelerations (:func:`ptcot_opt.peers.detection.fleet_conflicts`, ``"target"`` prediction).

Its class is named ``PTCOT`` like the resolution's, because BlueSky selects a method by its
class name; it lives in its own module for that reason. Imported by
:mod:`ptcot_opt.peers.bluesky_plugin`.
"""

from __future__ import annotations

from typing import Any

import bluesky as bs
from bluesky.traffic.asas import ConflictDetection

from .detection import fleet_conflicts
from .fleet import Fleet

__all__ = ["PTCOT"]


class PTCOT(ConflictDetection):
    """Exact PTCOT detection on BlueSky's traffic (``CDMETHOD PTCOT``; module doc)."""

    def detect(
        self, ownship: Any, intruder: Any, rpz: Any, hpz: Any, dtlookahead: Any
    ) -> tuple[Any, ...]:
        # BlueSky calls detect(traf, traf, ...): the zones and look-aheads are traf.cd's
        fleet = Fleet.from_bluesky(ownship, float(bs.sim.simt))  # no NORESO: detect them all
        return fleet_conflicts(fleet, "target").as_tuple()
