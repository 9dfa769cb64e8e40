"""Short-term predictions of BlueSky aircraft as ptcot trajectories (piecewise constant
acceleration in a plane).

* ``"state"``: straight flight at the current ground velocity (BlueSky's state-based
  prediction).
* ``"target"``: what BlueSky's own kinematics will do with the commands it flies now: turn
  towards the selected track at its bank angle's rate (``g tan φ / V``, the shorter way) and
  change speed towards the selected speed at ``axmax``, both at once, then fly straight
  (:func:`ptcot_opt.kinematics.target_trajectory`, pieces of at most :data:`PIECE` seconds).

The target track and speed are BlueSky's selected values (``traf.aporasas.trk`` and ``.tas``:
the autopilot's, or the resolution's while it is active), which an ADS-B target-state report
also carries.
"""

from __future__ import annotations

from ..kinematics import TURN_PIECE as PIECE
from ..kinematics import target_trajectory

__all__ = ["PIECE", "target_trajectory"]
