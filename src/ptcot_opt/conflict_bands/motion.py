"""The own aircraft's manoeuvres as constant-acceleration pieces: the kinematic bands' model,
flown as it is by the ``bands-resolution`` planner.

**Turn.** A constant-rate turn is not piecewise constant acceleration, so the turn is flown as
pieces that each rotate the velocity by at most :data:`TURN_STEP` (2°): a piece that turns by
``δ`` goes in a straight line in velocity space from ``v`` to ``v`` rotated by ``δ`` (a constant
acceleration), in the time

.. math:: D(δ) = \\max\\Bigl(\\frac{2\\tan(δ/2)}{ω_{max}},\\; \\frac{2V\\sin(δ/2)}{a_{max}}\\Bigr),

which keeps the turn rate ``|v × a| / |v|²`` (largest mid-piece, ``2 tan(δ/2) / D``) within
``turn_rate_max`` and ``|a| = 2 V sin(δ/2) / D`` within ``a_max`` at every instant (the
certificate's bounds). The speed dips by a factor ``cos(δ/2)`` mid-piece (1.5e-4 at 2°) and is
``V`` again at each piece end. A turn of ``Δψ`` is ``floor(|Δψ| / δ0)`` full pieces and one
partial piece of the remainder. With ``turn_rate_max=None`` only ``a_max`` limits the turn.
The average rate is then ``min(ω_max, a_max / V)`` to within ``δ0² / 24``: at 100 m/s and the
default limits (3°/s, 2 m/s²) it is ``a_max / V`` = 1.15°/s.

**Speed change.** Along the track at ``a_max``: one piece of ``|Δv| / a_max`` seconds.

Angles here are thesis headings (radians, counter-clockwise); the bands turn them into compass
tracks.
"""

from __future__ import annotations

import math

import numpy as np

from .._types import FloatArray
from ..exceptions import ScenarioError
from ..situation import Limits

__all__ = [
    "TURN_STEP",
    "piece_duration",
    "speed_change_controls",
    "turn_controls",
]


TURN_STEP = math.radians(2.0)
"""The largest heading change of one constant-acceleration piece of a turn (rad)."""


def piece_duration(delta: FloatArray | float, speed: float, limits: Limits) -> FloatArray:
    """Seconds to turn the velocity by ``|delta|`` rad in one constant-acceleration piece
    within ``turn_rate_max`` and ``a_max`` (0 for no turn)."""
    d = np.abs(np.asarray(delta, dtype=float)) * 0.5
    out = 2.0 * speed * np.sin(d) / limits.a_max
    if limits.turn_rate_max is not None:
        out = np.maximum(out, 2.0 * np.tan(d) / limits.turn_rate_max)
    return out


def _rot(v: FloatArray, ang: float) -> FloatArray:
    c, s = math.cos(ang), math.sin(ang)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def turn_controls(
    velocity: FloatArray, dpsi: float, limits: Limits, *, step: float = TURN_STEP
) -> tuple[FloatArray, FloatArray]:
    """The turn by ``dpsi`` rad (counter-clockwise > 0) from ``velocity`` as pieces.

    Returns ``(durations (n,), accelerations (n, 2))``; the velocity after the last piece is
    ``velocity`` rotated by ``dpsi`` exactly, at the same speed. Empty arrays for no turn.
    """
    v = np.asarray(velocity, dtype=float)
    V = float(math.hypot(*v))
    if V <= 0.0:
        raise ScenarioError("velocity: a turn needs a moving aircraft")
    mag = abs(float(dpsi))
    n_full = math.floor(mag / step * (1.0 + 1e-15))
    rem = mag - n_full * step
    if rem <= 1e-15 * max(1.0, mag):
        rem = 0.0
    sign = 1.0 if dpsi >= 0.0 else -1.0
    angles = [step] * n_full + ([rem] if rem > 0.0 else [])
    base = math.atan2(v[1], v[0])
    dur: list[float] = []
    acc: list[FloatArray] = []
    turned = 0.0
    for d in angles:
        v_a = V * np.array([math.cos(base + sign * turned), math.sin(base + sign * turned)])
        turned += d
        v_b = V * np.array([math.cos(base + sign * turned), math.sin(base + sign * turned)])
        D = float(piece_duration(d, V, limits))
        dur.append(D)
        acc.append((v_b - v_a) / D)
    if not dur:
        return np.empty(0), np.empty((0, 2))
    return np.array(dur), np.array(acc)


def speed_change_controls(
    velocity: FloatArray, speed: float, limits: Limits
) -> tuple[FloatArray, FloatArray]:
    """Reach ``speed`` along the current track at ``Limits.a_along`` (``a_max``, or
    ``a_long_max`` if lower): one piece, or none."""
    v = np.asarray(velocity, dtype=float)
    V = float(math.hypot(*v))
    if V <= 0.0:
        raise ScenarioError("velocity: a speed change along the track needs a moving aircraft")
    dv = float(speed) - V
    if dv == 0.0:
        return np.empty(0), np.empty((0, 2))
    e = v / V
    a_sp = limits.a_along
    return np.array([abs(dv) / a_sp]), (math.copysign(a_sp, dv) * e)[None, :]
