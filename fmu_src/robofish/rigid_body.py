"""Rigid-body mass, inertia and Coriolis of a prolate-ellipsoid fish, CG at the origin.

Sources: paper eqs 13-18, 22 and 24; Fossen (2011) eqs 3.44 (M_RB) and 3.57 (C_RB in
the linear-velocity-independent form). Inertia of a solid ellipsoid with semi-axes
a > b = c: Ix = 2/5 m b^2, Iy = Iz = 1/5 m (a^2 + b^2).
"""
from __future__ import annotations

import math

import numpy as np

from .kernels import kernel
from .kinematics import cross, skew


def ellipsoid_volume(a: float, b: float) -> float:
    """Volume 4/3 pi a b^2 of a prolate ellipsoid [m3]."""
    return 4.0 / 3.0 * math.pi * a * b * b


def ellipsoid_inertia(mass: float, a: float, b: float) -> np.ndarray:
    """[Ix, Iy, Iz] of a solid prolate ellipsoid about its centre [kg m2]."""
    ix = 0.4 * mass * b * b
    iyz = 0.2 * mass * (a * a + b * b)
    return np.array([ix, iyz, iyz])


def fish_inertia(fish) -> np.ndarray:
    """[Ix, Iy, Iz] of the whole fish about its CG [kg m2]: the hull's ellipsoid, its centre
    moved forward by d = sum m_j |x_j| / m_hull so that the CG of hull and tail links
    (point masses at the straight links' midpoints x_j) is the origin (a ballasted robot),
    plus the links' m_j x_j^2 in pitch and yaw (parallel-axis theorem)."""
    hull = fish.mass
    stations = np.asarray(fish.link_stations())
    masses = np.asarray(fish.link_masses, dtype=float)
    shift = float(-(masses * stations).sum()) / hull
    links = float((masses * stations ** 2).sum())
    inertia = ellipsoid_inertia(hull, fish.semi_length, fish.body_radius)
    return inertia + np.array([0.0, hull * shift ** 2 + links, hull * shift ** 2 + links])


def rigid_body_mass(mass: float, inertia: np.ndarray) -> np.ndarray:
    """Diagonal of M_RB = diag(m, m, m, Ix, Iy, Iz) (paper eq. 22)."""
    return np.array([mass, mass, mass, *inertia])


def rigid_body_coriolis_matrix(mass: float, inertia: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C_RB(nu) = [[m S(nu2), 0], [0, -S(I nu2)]] (Fossen eq. 3.57, CG at the origin)."""
    c = np.zeros((6, 6))
    c[:3, :3] = mass * skew(nu[3:])
    c[3:, 3:] = -skew(inertia * nu[3:])
    return c


@kernel
def rigid_body_coriolis(mass: float, inertia, nu) -> tuple[float, ...]:
    """C_RB(nu) nu = [m w x v, w x (I w)] [N, N m]; same product as the matrix above."""
    u, v, w, p, q, r = nu
    ix, iy, iz = inertia
    lin = cross((p, q, r), (u, v, w))
    ang = cross((p, q, r), (ix * p, iy * q, iz * r))
    return mass * lin[0], mass * lin[1], mass * lin[2], ang[0], ang[1], ang[2]
