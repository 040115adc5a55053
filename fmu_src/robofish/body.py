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
from .kinematics import cross, euler_from_rotation, quaternion_from_euler, quaternion_rate, quaternion_rotation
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

    def derivative(self, x: np.ndarray, tau: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
        """x_dot for state x, body force tau [N, N m] and NED current [m/s]."""
        q = x[3:7]
        nu = x[7:]
        rot = quaternion_rotation(q)
        nu_c = body_current(rot, current_ned)
        nu_r = nu - nu_c
        nu_c_dot = np.concatenate((-cross(nu[3:], nu_c[:3]), np.zeros(3)))
        rhs = (tau - rigid_body_coriolis(self.mass, self.inertia, nu)
               - added_mass_coriolis(self.m_added, nu_r) + self.drag.force(nu_r)
               + self.m_added * nu_c_dot
               - restoring_force(rot, self.weight, self.buoyancy, self.fish.cb_height))
        return np.concatenate((rot @ nu[:3], quaternion_rate(q, nu[3:]), rhs / self.m_total))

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
