"""Kinematics: rotation matrices, Euler-angle rates and unit quaternions.

Sources: Fossen (2011) Handbook of Marine Craft Hydrodynamics and Motion Control,
ch. 2 (eqs 2.18, 2.28-2.29 for Rzyx/Tzyx, 2.64-2.66 for quaternions); the paper's
eqs 4-8. Euler angles zyx (roll phi, pitch theta, yaw psi) in rad. Quaternions are
q = [eta, eps1, eps2, eps3], scalar first, as in Fossen.

The body state integrates the quaternion, so the Euler singularity at theta = +-90 deg
never enters the dynamics; Euler angles are outputs only. `euler_rate_matrix` (T)
refuses the singular attitude with a clear error.
"""
from __future__ import annotations

import math

import numpy as np

from .kernels import kernel


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(a), S(a) b = a x b (Fossen eq. 2.10)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@kernel
def cross(a, b) -> tuple[float, float, float]:
    """a x b of two 3-vectors (tuples or arrays) as floats (np.cross costs ~20 us a call)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_b^n(Theta) = Rz(psi) Ry(theta) Rx(phi), body to NED (Fossen eq. 2.18, paper eq. 6)."""
    return np.array(euler_rotation_entries(phi, theta, psi)).reshape(3, 3)


@kernel
def euler_rotation_entries(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """The nine entries of R_b^n(Theta), row by row (Fossen eq. 2.18)."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    return (cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth,
            sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph,
            -sth, cth * sph, cth * cph)


def check_euler_attitude(theta: float) -> None:
    """ValueError within 1e-6 rad of theta = +-90 deg, where T(Theta) is singular."""
    if abs(math.cos(theta)) < 1e-6:
        raise ValueError(f"pitch theta = {math.degrees(theta):.4f} deg is at the Euler singularity "
                         "(+-90 deg); use the quaternion attitude")


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """T(Theta): Euler-angle rates from body rates (Fossen eq. 2.28, paper eq. 7).

    Raises ValueError within 1e-6 rad of theta = +-90 deg, where T is singular.
    """
    check_euler_attitude(theta)
    return np.array(euler_rate_entries(phi, theta)).reshape(3, 3)


@kernel
def euler_rate_entries(phi: float, theta: float) -> tuple[float, ...]:
    """The nine entries of T(Theta), row by row (Fossen eq. 2.28); singular at theta = +-90 deg."""
    sph, cph, cth, tth = math.sin(phi), math.cos(phi), math.cos(theta), math.tan(theta)
    return 1.0, sph * tth, cph * tth, 0.0, cph, -sph, 0.0, sph / cth, cph / cth


def jacobian(eta: np.ndarray) -> np.ndarray:
    """J(eta) = blkdiag(R, T), eta_dot = J(eta) nu (paper eq. 8)."""
    j = np.zeros((6, 6))
    j[:3, :3] = rotation_matrix(eta[3], eta[4], eta[5])
    j[3:, 3:] = euler_rate_matrix(eta[3], eta[4])
    return j


def quaternion_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion of the zyx Euler angles (Fossen eq. 2.71 inverse, euler2q)."""
    c = [math.cos(0.5 * a) for a in (phi, theta, psi)]
    s = [math.sin(0.5 * a) for a in (phi, theta, psi)]
    return np.array([
        c[0] * c[1] * c[2] + s[0] * s[1] * s[2],
        s[0] * c[1] * c[2] - c[0] * s[1] * s[2],
        c[0] * s[1] * c[2] + s[0] * c[1] * s[2],
        c[0] * c[1] * s[2] - s[0] * s[1] * c[2],
    ])


@kernel
def rotation_entries(e0: float, e1: float, e2: float, e3: float) -> tuple[float, ...]:
    """The nine entries of R_b^n(q), row by row, for a unit quaternion (Fossen eq. 2.72)."""
    return (1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e3 * e0), 2 * (e1 * e3 + e2 * e0),
            2 * (e1 * e2 + e3 * e0), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e1 * e0),
            2 * (e1 * e3 - e2 * e0), 2 * (e2 * e3 + e1 * e0), 1 - 2 * (e1 * e1 + e2 * e2))


def quaternion_rotation(q: np.ndarray) -> np.ndarray:
    """R_b^n(q) for a unit quaternion (Fossen eq. 2.72, Rquat)."""
    return np.array(rotation_entries(*(float(v) for v in q))).reshape(3, 3)


@kernel
def quaternion_rate(q, omega) -> tuple[float, float, float, float]:
    """q_dot = T_q(q) omega for body rates omega = [p, q, r] (Fossen eq. 2.86)."""
    e0, e1, e2, e3 = q
    p, qq, r = omega
    return (0.5 * (-e1 * p - e2 * qq - e3 * r), 0.5 * (e0 * p - e3 * qq + e2 * r),
            0.5 * (e3 * p + e0 * qq - e1 * r), 0.5 * (-e2 * p + e1 * qq + e0 * r))


def euler_from_rotation(rot: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) [rad] of a rotation matrix, psi in (-pi, pi] (Fossen R2euler)."""
    return euler_from_entries(rot[0, 0], rot[1, 0], rot[2, 0], rot[2, 1], rot[2, 2])


@kernel
def euler_from_entries(r00: float, r10: float, r20: float, r21: float, r22: float) -> tuple[float, float, float]:
    """(phi, theta, psi) [rad] from the entries of R that fix them (Fossen R2euler)."""
    return math.atan2(r21, r22), -math.asin(max(-1.0, min(1.0, r20))), math.atan2(r10, r00)


@kernel
def to_body(rot, vector) -> tuple[float, float, float]:
    """R^T v: a NED vector in body coordinates, R given as its nine entries row by row."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    vn, ve, vd = vector[0], vector[1], vector[2]
    return r00 * vn + r10 * ve + r20 * vd, r01 * vn + r11 * ve + r21 * vd, r02 * vn + r12 * ve + r22 * vd


@kernel
def wrap_angle(angle: float) -> float:
    """Angle mapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
