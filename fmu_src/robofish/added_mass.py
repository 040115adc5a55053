"""Hydrodynamic added mass of a prolate ellipsoid and its Coriolis terms.

Sources: paper eqs 26-32; Fossen (2011) section 6.2.3 and MSS `imlay61.m`; Lamb (1932)
Hydrodynamics, art. 373, for the k-factors; Imlay (1961) for k'. C_A is the paper's
eq. 27 (Fossen eq. 6.43 with a diagonal M_A). Roll added inertia is zero in this
potential-flow theory and kept zero here (the rigid body's Ix keeps M invertible).

The full C_A is kept, the destabilising Munk yaw moment (mA2 - mA1) u v included: a
swimming fish is yaw-stabilised by the reactive force of its own tail (propulsion
FMU) and the fin cross-flow drag, not by deleting terms.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .kinematics import cross


def lamb_k_factors(a: float, b: float) -> tuple[float, float, float]:
    """Lamb's k1 (surge), k2 (sway, heave) and k' (pitch, yaw) for semi-axes a > b = c."""
    if not 0.0 < b < a:
        raise ValueError(f"prolate ellipsoid needs 0 < b < a, got a = {a:g} m, b = {b:g} m")
    e = math.sqrt(1.0 - (b / a) ** 2)
    log_term = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e ** 3 * (0.5 * log_term - e)
    beta0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e ** 3) * log_term
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    k_rot = e ** 4 * (beta0 - alpha0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)))
    return k1, k2, k_rot


def added_mass(water_density: float, a: float, b: float) -> np.ndarray:
    """Diagonal of M_A = diag(k1 m, k2 m, k2 m, 0, k' Iy, k' Iz), m the displaced mass (eq. 26)."""
    k1, k2, k_rot = lamb_k_factors(a, b)
    m_water = water_density * 4.0 / 3.0 * math.pi * a * b * b
    i_water = 0.2 * m_water * (a * a + b * b)
    return np.array([k1 * m_water, k2 * m_water, k2 * m_water, 0.0, k_rot * i_water, k_rot * i_water])


def added_mass_coriolis_matrix(ma: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """C_A(nu_r) of the paper's eq. 27 for M_A = diag(ma)."""
    u, v, w, p, q, r = nu_r
    a1, a2, a3, a4, a5, a6 = ma
    return np.array([
        [0, 0, 0, 0, a3 * w, -a2 * v],
        [0, 0, 0, -a3 * w, 0, a1 * u],
        [0, 0, 0, a2 * v, -a1 * u, 0],
        [0, a3 * w, -a2 * v, 0, a6 * r, -a5 * q],
        [-a3 * w, 0, a1 * u, -a6 * r, 0, a4 * p],
        [a2 * v, -a1 * u, 0, a5 * q, -a4 * p, 0],
    ], dtype=float)


@kernel
def added_mass_coriolis(ma, nu_r) -> tuple[float, ...]:
    """C_A(nu_r) nu_r = [w x (A11 v), v x (A11 v) + w x (A22 w)] [N, N m] (Fossen eq. 6.43 times nu_r)."""
    u, v, w, p, q, r = nu_r
    a1, a2, a3, a4, a5, a6 = ma
    lin = (a1 * u, a2 * v, a3 * w)
    f = cross((p, q, r), lin)
    m1 = cross((u, v, w), lin)
    m2 = cross((p, q, r), (a4 * p, a5 * q, a6 * r))
    return f[0], f[1], f[2], m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2]
