"""6-DOF body dynamics of the fish (paper eq. 9 with the current of eq. 39).

Equation (Fossen 2011 eq. 10.1, irrotational current):
M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau,
nu_r = nu - nu_c, nu_c = [R^T V_c, 0]. For a current constant in NED,
nu_c_dot = [-w x v_c, 0]; a slowly varying current speed is taken quasi-steady
(its time derivative is neglected). With M_RB and M_A diagonal (CG at the origin,
ellipsoid symmetry), (M_RB + M_A) nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r
+ D-force + M_A nu_c_dot - g.

State x = [n, e, d, q0, q1, q2, q3, u, v, w, p, q, r]: NED position [m], unit
quaternion (Fossen eq. 2.86, no Euler singularity), body velocities [m/s, rad/s].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .added_mass import added_mass, added_mass_coriolis
from .current import body_current
from .damping import DragModel, drag_model
from .kinematics import (cross, euler_from_rotation, quaternion_from_euler, quaternion_rate, quaternion_rotation,
                         rotation_entries)
from .parameters import Fish, Water
from .restoring import restoring_force
from .rigid_body import ellipsoid_inertia, rigid_body_coriolis, rigid_body_mass

STATE_SIZE = 13


@dataclass(frozen=True)
class BodyModel:
    """Precomputed constants of one fish in one water; `derivative` is the ODE."""
    fish: Fish
    water: Water
    mass: float
    inertia: np.ndarray         # [Ix, Iy, Iz] [kg m2]
    m_added: np.ndarray         # diagonal of M_A
    m_total: np.ndarray         # diagonal of M_RB + M_A
    drag: DragModel
    weight: float
    buoyancy: float
    inertia_list: tuple[float, ...] = ()     # the arrays above as floats, for the derivative
    m_added_list: tuple[float, ...] = ()
    m_total_list: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for name in ("inertia", "m_added", "m_total"):
            object.__setattr__(self, f"{name}_list", tuple(float(v) for v in getattr(self, name)))

    def derivative(self, x: np.ndarray, tau: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
        """x_dot for state x, body force tau [N, N m] and NED current [m/s].

        Plain float arithmetic on the 13 states (numpy on 3-vectors costs more than it
        saves); the drag's strip sums stay vectorised."""
        _, _, _, e0, e1, e2, e3, u, v, w, p, q, r = x.tolist()
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(e0, e1, e2, e3)
        cn, ce, cd = (float(c) for c in current_ned)
        uc, vc, wc = r00 * cn + r10 * ce + r20 * cd, r01 * cn + r11 * ce + r21 * cd, r02 * cn + r12 * ce + r22 * cd
        nu_r = (u - uc, v - vc, w - wc, p, q, r)
        nu_c_dot = cross((uc, vc, wc), (p, q, r))            # -w x v_c = v_c x w
        c_rb = rigid_body_coriolis(self.mass, self.inertia_list, (u, v, w, p, q, r))
        c_a = added_mass_coriolis(self.m_added_list, nu_r)
        damping = self.drag.force(nu_r)
        g = restoring_force((r20, r21, r22), self.weight, self.buoyancy, self.fish.cb_height)
        ma, mt = self.m_added_list, self.m_total_list
        nu_dot = [(float(tau[i]) - c_rb[i] - c_a[i] + float(damping[i]) - g[i]
                   + (ma[i] * nu_c_dot[i] if i < 3 else 0.0)) / mt[i] for i in range(6)]
        return np.array([r00 * u + r01 * v + r02 * w, r10 * u + r11 * v + r12 * w, r20 * u + r21 * v + r22 * w,
                         *quaternion_rate((e0, e1, e2, e3), (p, q, r)), *nu_dot])

    def kinetic_energy(self, nu: np.ndarray) -> float:
        """1/2 nu^T (M_RB + M_A) nu [J], conserved by the Coriolis terms."""
        return 0.5 * float(np.sum(self.m_total * nu * nu))


def body_model(fish: Fish, water: Water) -> BodyModel:
    """The body ODE of `fish` in `water`."""
    a, b = fish.semi_length, fish.body_radius
    inertia = ellipsoid_inertia(fish.mass, a, b)
    m_added = added_mass(water.water_density, a, b)
    return BodyModel(fish=fish, water=water, mass=fish.mass, inertia=inertia, m_added=m_added,
                     m_total=rigid_body_mass(fish.mass, inertia) + m_added, drag=drag_model(fish, water),
                     weight=fish.mass * water.gravity,
                     buoyancy=water.water_density * water.gravity * fish.volume)


def initial_state(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Body state from eta = [n, e, d, phi, theta, psi] and nu (SI, rad)."""
    return np.concatenate((eta[:3], quaternion_from_euler(*eta[3:]), nu))


def normalize(x: np.ndarray) -> np.ndarray:
    """The state with its quaternion projected back to unit length."""
    x = x.copy()
    x[3:7] /= np.linalg.norm(x[3:7])
    return x


def eta_of(x: np.ndarray) -> np.ndarray:
    """eta = [n, e, d, phi, theta, psi] [m, rad] of a body state."""
    return np.concatenate((x[:3], euler_from_rotation(quaternion_rotation(x[3:7]))))


def relative_velocity(x: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """nu_r = nu - nu_c [m/s, rad/s] of a body state in a current."""
    return x[7:] - body_current(quaternion_rotation(x[3:7]), current_ned)
