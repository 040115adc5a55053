"""Hydrodynamic added mass of a prolate ellipsoid and its Coriolis terms.

Sources: paper eqs 26-32; Fossen (2011) section 6.2.3 and MSS `imlay61.m`; Lamb (1932)
Hydrodynamics, art. 373, for the k-factors; Imlay (1961) for k'. The hull's roll added
inertia is zero in this potential-flow theory; the fins and tail links add theirs, and
their sway, heave, yaw and pitch added mass with the couplings between them
(`appendage_added_mass`), so M_A is a full symmetric 6x6. C_A is Fossen's eq. 6.43 for
it, the paper's eq. 27 for the diagonal hull alone.

The full C_A is kept, the destabilising Munk yaw moment (mA2 - mA1) u v included: a
swimming fish is yaw-stabilised by the reactive force of its own tail (propulsion
FMU) and the fin cross-flow drag, not by deleting terms.
"""
from __future__ import annotations

import math

import numpy as np

from .kernels import kernel
from .kinematics import cross, skew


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


def plate_added_mass(rho: float, extent: float, chord: float) -> tuple[float, float]:
    """(translation [kg], rotation about its own centre line [kg m2]) added mass of a flat plate
    of `extent` x `chord` moving normal to itself, by strips: pi/4 rho extent^2 and
    pi/128 rho extent^4 per unit chord (Newman 1977, Marine Hydrodynamics, table 4.2)."""
    return 0.25 * math.pi * rho * extent ** 2 * chord, math.pi / 128.0 * rho * extent ** 4 * chord


def appendage_added_mass(plates: dict, rho: float) -> np.ndarray:
    """6x6 added mass of the fins and tail links (damping.fin_plates), tail straight: each
    plate adds m J^T J for the body velocity J nu normal to it at its centre (vertical
    plates: v - z p + x r; horizontal ones: w + y p - x q), plus its own rotation in roll.
    Isolated plates in strip theory: the hull's presence, which raises the fins' added mass,
    and the fins' interference are left out."""
    out = np.zeros((6, 6))
    for kind, plate_list in plates.items():
        for plate in plate_list:
            mass, inertia = plate_added_mass(rho, plate.extent, plate.chord)
            j = np.zeros(6)
            if kind == "vertical":
                j[1], j[3], j[5] = 1.0, -plate.offset, plate.x
            else:
                j[2], j[3], j[4] = 1.0, plate.offset, -plate.x
            out += mass * np.outer(j, j)
            out[3, 3] += inertia
    return out


def added_mass_coriolis_matrix(m_a: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """C_A(nu_r) = [[0, -S(a1)], [-S(a1), -S(a2)]], [a1, a2] = M_A nu_r, for a symmetric M_A
    (Fossen 2011 eq. 6.43, MSS `m2c`); the paper's eq. 27 when M_A is diagonal."""
    a = m_a @ nu_r
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(a[:3])
    c[3:, :3] = -skew(a[:3])
    c[3:, 3:] = -skew(a[3:])
    return c


@kernel
def added_mass_coriolis(m_a, nu_r) -> tuple[float, ...]:
    """C_A(nu_r) nu_r = [w x a1, v x a1 + w x a2] [N, N m], [a1, a2] = M_A nu_r, for the 6x6
    M_A as 36 numbers row by row (the product of the matrix above with nu_r)."""
    a = [0.0] * 6
    for i in range(6):
        for k in range(6):
            a[i] += m_a[6 * i + k] * nu_r[k]
    lin, ang = (a[0], a[1], a[2]), (a[3], a[4], a[5])
    f = cross((nu_r[3], nu_r[4], nu_r[5]), lin)
    m1 = cross((nu_r[0], nu_r[1], nu_r[2]), lin)
    m2 = cross((nu_r[3], nu_r[4], nu_r[5]), ang)
    return f[0], f[1], f[2], m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2]
