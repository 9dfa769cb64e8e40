"""The PTCOT polynomial (thesis eq. 3.19-3.20), ours and the thesis's printed coefficients.

The thesis writes the squared separation of two constant-acceleration aircraft as
``ds² = A Δt⁴ + B Δt³ + C Δt² + D Δt + E`` and solves ``ds² - (rU + rT)² = 0``. In relative
coordinates ``p = U - T``, ``v = V_U - V_T``, ``a = a_U - a_T`` the exact coefficients are

    A = |a|²/4,   B = v·a,   C = |v|² + p·a,   D = 2 p·v,   E = |p|².

The thesis prints ``A = |a_U - a_T|²``, four times too large: position carries ``a t²/2``, so
``|a t²/2|² = |a|² t⁴ / 4``. Its B, C, D and E are right. Every printed table has ``a = 0``, so no
table shows the difference (see ``benchmarks/REPRODUCTION.md``).

>>> from ptcot_opt import Aircraft
>>> u = Aircraft((0, 0), (10, 0), 1.0, acceleration=(2, 0))
>>> t = Aircraft((0, 0), (0, 0), 1.0)
>>> ptcot_coefficients(u, t)[0], thesis_coefficients(u, t)[0]
(1.0, 4.0)
"""

from __future__ import annotations

import numpy as np

from ..kinematics import Aircraft

__all__ = ["ptcot_coefficients", "ptcot_polynomial", "thesis_coefficients"]


def ptcot_coefficients(
    own: Aircraft, intruder: Aircraft
) -> tuple[float, float, float, float, float]:
    """Exact (A, B, C, D, E) of ``ds²(t)`` for two constant-acceleration aircraft."""
    p = own.p - intruder.p
    v = own.v - intruder.v
    a = own.a - intruder.a
    return (
        float(0.25 * (a @ a)),
        float(v @ a),
        float(v @ v + p @ a),
        float(2.0 * (p @ v)),
        float(p @ p),
    )


def ptcot_polynomial(own: Aircraft, intruder: Aircraft) -> np.ndarray:
    """Descending coefficients of ``ds²(t) - (rU + rT)²`` (eq. 3.20 with the corrected A)."""
    A, B, C, D, E = ptcot_coefficients(own, intruder)
    R = own.radius + intruder.radius
    return np.array([A, B, C, D, E - R * R])


def thesis_coefficients(
    uav: Aircraft, target: Aircraft
) -> tuple[float, float, float, float, float]:
    """(A, B, C, D, E) exactly as printed under eq. 3.19, term by term.

    Kept to document and test the thesis: B..E equal :func:`ptcot_coefficients`; A is 4× too
    large.
    """
    (XU, YU), (XT, YT) = uav.position, target.position
    (VUX, VUY), (VTX, VTY) = uav.velocity, target.velocity
    (aUX, aUY), (aTX, aTY) = uav.acceleration, target.acceleration
    A = (aUX**2 + aUY**2 + aTX**2 + aTY**2) - 2 * (aUX * aTX + aUY * aTY)
    B = (aUX * VUX + aUY * VUY + aTX * VTX + aTY * VTY) - (
        aUX * VTX + aUY * VTY + aTX * VUX + aTY * VUY
    )
    C = (
        (VUX**2 + VUY**2 + VTX**2 + VTY**2)
        + (aUX * XU + aUY * YU + aTX * XT + aTY * YT)
        - (aUX * XT + aUY * YT + aTX * XU + aTY * YU + 2 * VUX * VTX + 2 * VUY * VTY)
    )
    D = 2 * (VUX * XU + VUY * YU + VTX * XT + VTY * YT) - 2 * (
        VUX * XT + VUY * YT + VTX * XU + VTY * YU
    )
    E = XU**2 + YU**2 + XT**2 + YT**2 - 2 * XU * XT - 2 * YU * YT
    return (float(A), float(B), float(C), float(D), float(E))
