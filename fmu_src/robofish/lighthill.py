"""Caudal-fin reactive force by Lighthill's large-amplitude elongated-body theory.

Sources: Lighthill (1971) Proc. R. Soc. B 179, 125-138, eq. 21 (the reactive force at
the trailing edge); paper eq. 37; MODEL.md. With t the fin's unit tangent toward the
head and V the trailing edge's velocity relative to the water, w = V_y t_x - V_x t_y
is the velocity normal to the fin, and the force on the fish is
F = m_v w [V_y, -V_x] - 1/2 m_v w^2 t, m_v = pi/4 rho s^2 beta the virtual mass per
unit length at the trailing edge (fin span s, beta the calibration coefficient).
Lighthill's third term, -d/dt of the lateral momentum along the body, has zero cycle
mean and is dropped: the body's recoil is carried by its own added mass instead.
For small amplitude the cycle mean is T = 1/2 m_v <h_t^2 - U^2 h_x^2> (Lighthill 1960).
"""
from __future__ import annotations

import math

from .jit import kernel


def virtual_mass(water_density: float, span: float, beta: float) -> float:
    """m_v = pi/4 rho s^2 beta, virtual mass per unit length at the trailing edge [kg/m]."""
    return 0.25 * math.pi * water_density * span * span * beta


@kernel
def reactive_force(m_v: float, tangent: tuple[float, float], velocity: tuple[float, float]) -> tuple[float, float]:
    """(F_x, F_y) [N] on the fish, for the fin tangent toward the head and the trailing
    edge's velocity relative to the water [m/s], both in body coordinates."""
    tx, ty = tangent
    vx, vy = velocity
    w = vy * tx - vx * ty
    return m_v * w * vy - 0.5 * m_v * w * w * tx, -m_v * w * vx - 0.5 * m_v * w * w * ty


def small_amplitude_thrust(m_v: float, lateral_velocity: float, slope: float, speed: float) -> float:
    """Instantaneous 1/2 m_v (h_t^2 - U^2 h_x^2) [N]; its cycle mean is Lighthill's thrust."""
    return 0.5 * m_v * (lateral_velocity ** 2 - speed ** 2 * slope ** 2)
