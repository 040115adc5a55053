"""Caudal-fin reactive force by Lighthill's large-amplitude elongated-body theory.

Sources: Lighthill (1971) Proc. R. Soc. B 179, 125-138, eq. 21 (the reactive force at
the trailing edge); paper eq. 37. With t the fin's unit tangent toward the
head and V the trailing edge's velocity relative to the water, w = V_y t_x - V_x t_y
is the velocity normal to the fin, and the force on the fish is
F = m_v w [V_y, -V_x] - 1/2 m_v w^2 t, m_v = pi/4 rho s^2 beta kappa the virtual mass
per unit length at the trailing edge: pi/4 rho s^2 is the two-dimensional added mass of
the fin's cross-section, a flat plate of span s (beta = 1, Thrust), and kappa the
finite-span factor of a fin of aspect ratio A (`finite_span_factor`). Lighthill's third
term, the rate of change of the water's momentum along the tail, is propulsor.py's.
For small amplitude the cycle mean is T = 1/2 m_v <h_t^2 - U^2 h_x^2> (Lighthill 1960).
"""
from __future__ import annotations

import math

from .kernels import kernel


def virtual_mass(water_density: float, span: float, beta: float, aspect_ratio: float = 0.0) -> float:
    """m_v = pi/4 rho s^2 beta kappa(A), virtual mass per unit length at the trailing edge
    [kg/m] of a fin of span s [m] and aspect ratio A (0: the slender limit, kappa = 1)."""
    return 0.25 * math.pi * water_density * span * span * beta * finite_span_factor(aspect_ratio)


def finite_span_factor(aspect_ratio: float) -> float:
    """kappa = 4 / (2 + sqrt(A^2 + 4)): Helmbold's (1942) lift slope of a wing of aspect
    ratio A, 2 pi A / (2 + sqrt(A^2 + 4)), over the slender-wing one, pi A / 2 (Jones 1946,
    NACA Report 835), which Lighthill's trailing-edge force is: 1 for a slender fin,
    0.77 for the default caudal fin (A = span / chord = 2.5)."""
    return 4.0 / (2.0 + math.sqrt(aspect_ratio * aspect_ratio + 4.0))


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
