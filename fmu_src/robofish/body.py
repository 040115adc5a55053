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

import math
from dataclasses import dataclass

import numpy as np

from .added_mass import added_mass, added_mass_coriolis
from .current import body_current
from .damping import DragModel, drag_force, drag_model
from .integrators import rk4_stage, rk4_update, substeps
from .jit import kernel, vector
from .kinematics import (cross, euler_from_entries, euler_from_rotation, quaternion_from_euler, quaternion_rate,
                         quaternion_rotation, rotation_entries, to_body)
from .parameters import Fish, Water
from .restoring import restoring_force
from .rigid_body import ellipsoid_inertia, rigid_body_coriolis, rigid_body_mass

STATE_SIZE = 13


@kernel
def body_derivative_into(out, x, tau, current_ned, mass, inertia, m_added, m_total, weight, buoyancy, cb_height,
                         rho, axial, roll, sway_x, sway_cda, heave_x, heave_cda) -> None:
    """x_dot into `out` for state x, body force tau [N, N m] and NED current [m/s]; the
    constants are `BodyModel.params` (from rho on those of damping.drag_force)."""
    e0, e1, e2, e3 = x[3], x[4], x[5], x[6]
    u, v, w, p, q, r = x[7], x[8], x[9], x[10], x[11], x[12]
    rot = rotation_entries(e0, e1, e2, e3)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    uc, vc, wc = to_body(rot, current_ned)
    nu_r = (u - uc, v - vc, w - wc, p, q, r)
    nu_c_dot = cross((uc, vc, wc), (p, q, r))            # -w x v_c = v_c x w
    c_rb = rigid_body_coriolis(mass, inertia, (u, v, w, p, q, r))
    c_a = added_mass_coriolis(m_added, nu_r)
    damping = drag_force(nu_r, rho, axial, roll, sway_x, sway_cda, heave_x, heave_cda)
    g = restoring_force((r20, r21, r22), weight, buoyancy, cb_height)
    out[0] = r00 * u + r01 * v + r02 * w
    out[1] = r10 * u + r11 * v + r12 * w
    out[2] = r20 * u + r21 * v + r22 * w
    out[3], out[4], out[5], out[6] = quaternion_rate((e0, e1, e2, e3), (p, q, r))
    for i in range(6):
        current_term = m_added[i] * nu_c_dot[i] if i < 3 else 0.0
        out[7 + i] = (tau[i] - c_rb[i] - c_a[i] + damping[i] - g[i] + current_term) / m_total[i]


@kernel
def body_derivative(x, tau, current_ned, *params) -> np.ndarray:
    """x_dot for state x, body force tau [N, N m] and NED current [m/s] (`body_derivative_into`)."""
    out = np.empty(STATE_SIZE)
    body_derivative_into(out, x, tau, current_ned, *params)
    return out


@kernel
def normalize_into(x: np.ndarray) -> None:
    """Project the state's quaternion back to unit length, in place."""
    norm = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
    for i in range(3, 7):
        x[i] /= norm


def normalize(x: np.ndarray) -> np.ndarray:
    """The state with its quaternion projected back to unit length."""
    x = np.array(x, dtype=float)
    normalize_into(x)
    return x


@kernel
def body_advance(x, tau, current_ned, h: float, substeps: int, mass, inertia, m_added, m_total, weight, buoyancy,
                 cb_height, rho, axial, roll, sway_x, sway_cda, heave_x, heave_cda) -> np.ndarray:
    """x after a step h [s] at constant tau and current: `substeps` RK4 steps, the
    quaternion normalised after each. The constants are spelt out, not *args: numba
    types a star argument slowly (5 us a call)."""
    params = (mass, inertia, m_added, m_total, weight, buoyancy, cb_height, rho, axial, roll, sway_x, sway_cda,
              heave_x, heave_cda)
    x = x.copy()
    k1, k2, k3, k4, stage = (np.empty(STATE_SIZE), np.empty(STATE_SIZE), np.empty(STATE_SIZE),
                             np.empty(STATE_SIZE), np.empty(STATE_SIZE))
    dt = h / substeps
    for _ in range(substeps):
        body_derivative_into(k1, x, tau, current_ned, *params)
        rk4_stage(stage, x, k1, 0.5 * dt)
        body_derivative_into(k2, stage, tau, current_ned, *params)
        rk4_stage(stage, x, k2, 0.5 * dt)
        body_derivative_into(k3, stage, tau, current_ned, *params)
        rk4_stage(stage, x, k3, dt)
        body_derivative_into(k4, stage, tau, current_ned, *params)
        rk4_update(x, k1, k2, k3, k4, dt)
        normalize_into(x)
    return x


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
    params: tuple = ()          # the constants above as `body_derivative` takes them (flat:
                                # numba types a tuple argument slowly)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", (
            float(self.mass), vector(self.inertia), vector(self.m_added), vector(self.m_total), float(self.weight),
            float(self.buoyancy), float(self.fish.cb_height), *self.drag.coefficients))

    def derivative(self, x: np.ndarray, tau: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
        """x_dot for state x, body force tau [N, N m] and NED current [m/s]."""
        return body_derivative(x, tau, current_ned, *self.params)

    def advance(self, x: np.ndarray, tau: np.ndarray, current_ned: np.ndarray, h: float,
                max_substep: float) -> np.ndarray:
        """x after a step h [s] by RK4 sub-steps of at most `max_substep` [s]."""
        return body_advance(x, tau, current_ned, float(h), substeps(h, max_substep), *self.params)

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


@kernel
def body_output_values(x, current_ned) -> np.ndarray:
    """[n, e, d, phi, theta, psi, nu, nu_r, speed over ground] [m, rad, m/s, rad/s] of body
    state x in a NED current (interface.BODY_OUTPUTS)."""
    rot = rotation_entries(x[3], x[4], x[5], x[6])
    uc, vc, wc = to_body(rot, current_ned)
    out = np.empty(19)
    out[0], out[1], out[2] = x[0], x[1], x[2]
    out[3], out[4], out[5] = euler_from_entries(rot[0], rot[3], rot[6], rot[7], rot[8])
    for i in range(6):
        out[6 + i] = x[7 + i]
    out[12], out[13], out[14] = x[7] - uc, x[8] - vc, x[9] - wc
    out[15], out[16], out[17] = x[10], x[11], x[12]
    out[18] = math.sqrt(x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    return out


def eta_of(x: np.ndarray) -> np.ndarray:
    """eta = [n, e, d, phi, theta, psi] [m, rad] of a body state."""
    return np.concatenate((x[:3], euler_from_rotation(quaternion_rotation(x[3:7]))))


def relative_velocity(x: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """nu_r = nu - nu_c [m/s, rad/s] of a body state in a current."""
    return x[7:] - body_current(quaternion_rotation(x[3:7]), current_ned)
