"""A BlueSky picture shared by the tests of ``peers.fleet`` and ``peers.resolver``."""

from __future__ import annotations

import math

import numpy as np

from ptcot_opt.peers.fleet import Fleet


def pair_fleet(**extra: object) -> Fleet:
    # own flies east at 200 m/s; the intruder comes from the north, 30 km ahead and 30 km up;
    # both within their speed envelope (72-250 m/s) unless ``v_hi`` says otherwise
    extra.setdefault("v_hi", np.full(2, 250.0))
    lat_i = math.degrees(30_000.0 / 6_371_000.0)
    lon_i = math.degrees(30_000.0 / 6_371_000.0)
    return Fleet.build(
        0.0,
        ("OWN", "INT"),
        lat=np.array([0.0, lat_i]),
        lon=np.array([0.0, lon_i]),
        v_east=np.array([200.0, 0.0]),
        v_north=np.array([0.0, -200.0]),
        **extra,
    )
