"""The propulsion subsystem as one ODE: gait phase, joint servos, tail and fin force.

Chain of the paper's Fig. 5: commanded tail-beat frequency, undulation angle and bias
-> travelling-wave joint commands (tail.GaitShape) -> servos (servo.py) -> tail
kinematics (tail.py) -> trailing-edge motion relative to the water -> Lighthill force
(lighthill.py) and its yaw moment N = x F_y - y F_x about the CG.

State z = [phase, theta_1..N, theta_dot_1..N]: gait phase [rad] (phase_dot = 2 pi f,
so a frequency change keeps the motion continuous), joint angles [rad] and rates
[rad/s]. The tail moves in the body's horizontal plane, so Z, K and M are zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .integrators import rk4_stage, rk4_update
from .jit import array, entry, kernel
from .lighthill import reactive_force, virtual_mass
from .parameters import Fish, Gait, Servo, Thrust, Water
from .servo import clip_rate_into, joint_acceleration, servo_constants
from .tail import GaitShape, gait_shape, joint_command, tip_kinematics


@kernel
def propulsion_derivative_into(out, z, frequency: float, scale: float, bias: float, amplitudes, phases,
                               natural_frequency: float, damping_ratio: float, max_angle: float,
                               max_rate: float) -> None:
    """z_dot into `out` for the tail-beat frequency [Hz], amplitude scale
    (tail.GaitShape.scale_for) and bias [rad]; the gait's joint amplitudes and phases,
    and the servo's constants (servo.servo_constants)."""
    n = len(amplitudes)
    out[0] = 2.0 * math.pi * frequency
    for j in range(n):
        command = joint_command(j, z[0], scale, bias, amplitudes, phases)
        out[1 + j] = z[1 + n + j]
        out[1 + n + j] = joint_acceleration(z[1 + j], z[1 + n + j], command, natural_frequency, damping_ratio,
                                            max_angle, max_rate)


@entry("f8[::1](f8[::1], f8, f8, f8, f8[::1])")
def propulsion_derivative(z, frequency: float, scale: float, bias: float, constants) -> np.ndarray:
    """z_dot (`propulsion_derivative_into`); `constants` is `Propulsor.constants`."""
    out = np.empty(len(z))
    propulsion_derivative_into(out, z, frequency, scale, bias, *unpack_propulsion_constants(constants)[:6])
    return out


def pack_propulsion_constants(shape: GaitShape, servo: Servo, links, fin_chord: float, x0: float,
                              m_v: float) -> np.ndarray:
    """The propulsion's constants in one array: [servo constants (4), fin chord, x of joint 0,
    m_v, N, joint amplitudes (N), joint phases (N), link lengths (N)];
    `unpack_propulsion_constants` reads it."""
    head = [*servo_constants(servo), fin_chord, x0, m_v, len(links)]
    return np.concatenate((head, shape.amplitudes, shape.phases, links)).astype(float)


@kernel
def unpack_propulsion_constants(c: np.ndarray) -> tuple:
    """(amplitudes, phases, natural frequency, damping ratio, max angle, max rate, links,
    fin chord, x0, m_v) of `pack_propulsion_constants`: the arguments of
    `propulsion_derivative_into` after the bias, then those of `tail_force` after nu_r."""
    n = int(c[7])
    return (c[8:8 + n], c[8 + n:8 + 2 * n], c[0], c[1], c[2], c[3], c[8 + 2 * n:8 + 3 * n], c[4], c[5], c[6])


@entry("UniTuple(f8, 8)(f8[::1], f8[::1], f8[::1])")
def tail_state_values(z, nu_r, constants) -> tuple[float, ...]:
    """`tail_force` for `Propulsor.constants`."""
    return tail_force(z, nu_r, *unpack_propulsion_constants(constants)[6:])


@kernel
def tail_force(z, nu_r, links, fin_chord: float, x0: float, m_v: float) -> tuple[float, ...]:
    """(X, Y, N, tip x, tip y, tip vx, tip vy, fin angle) [N, N m, m, m/s, rad] of the tail
    in state z for the body velocity nu_r relative to the water; link lengths [m], fin
    chord [m], x of joint 0 [m], virtual mass m_v [kg/m]."""
    n = len(links)
    x, y, vx, vy, fin_angle = tip_kinematics(z[1:1 + n], z[1 + n:], links, fin_chord, x0)
    u, v, r = nu_r[0], nu_r[1], nu_r[5]
    fx, fy = reactive_force(m_v, (math.cos(fin_angle), math.sin(fin_angle)), (u - r * y + vx, v + r * x + vy))
    return fx, fy, x * fy - y * fx, x, y, vx, vy, fin_angle


@kernel
def propulsion_advance(z, h: float, substeps: int, frequency: float, scale: float, bias: float, nu_r, nu_r_rate,
                       constants, mean) -> None:
    """Advance the state z in place over a step h [s] by `substeps` RK4 steps (joint
    rates clipped after each), and write into `mean` (6) the force averaged over the step
    by the trapezoidal rule on the sub-step ends [N, N m], the body velocity nu_r
    extrapolated with nu_r_rate [per s]; `constants` is `Propulsor.constants`."""
    params = unpack_propulsion_constants(constants)
    drive, tail = params[:6], params[6:]
    links, max_rate = tail[0], drive[5]
    n = len(links)
    dt = h / substeps
    k1, k2, k3, k4, stage = np.empty(len(z)), np.empty(len(z)), np.empty(len(z)), np.empty(len(z)), np.empty(len(z))
    nu = np.empty(6)
    fx, fy, fn, _, _, _, _, _ = tail_force(z, nu_r, *tail)
    total_x, total_y, total_n = 0.5 * fx, 0.5 * fy, 0.5 * fn
    for k in range(substeps):
        propulsion_derivative_into(k1, z, frequency, scale, bias, *drive)
        # A tail at rest under constant commands sits at a fixed point of this autonomous
        # ODE: the RK4 stages would return z unchanged, bit for bit.
        if frequency != 0.0 or np.any(k1 != 0.0):
            rk4_stage(stage, z, k1, 0.5 * dt)
            propulsion_derivative_into(k2, stage, frequency, scale, bias, *drive)
            rk4_stage(stage, z, k2, 0.5 * dt)
            propulsion_derivative_into(k3, stage, frequency, scale, bias, *drive)
            rk4_stage(stage, z, k3, dt)
            propulsion_derivative_into(k4, stage, frequency, scale, bias, *drive)
            rk4_update(z, k1, k2, k3, k4, dt)
            clip_rate_into(z[1 + n:], max_rate)
        for i in range(6):
            nu[i] = nu_r[i] + nu_r_rate[i] * ((k + 1) * dt)
        fx, fy, fn, _, _, _, _, _ = tail_force(z, nu, *tail)
        weight = 1.0 if k < substeps - 1 else 0.5
        total_x, total_y, total_n = total_x + weight * fx, total_y + weight * fy, total_n + weight * fn
    mean[:] = 0.0
    mean[0], mean[1], mean[5] = total_x / substeps, total_y / substeps, total_n / substeps


@entry("f8[::1](f8[::1], f8[::1], f8[::1], f8[::1])")
def propulsion_output_values(z, nu_r, mean_force, constants) -> np.ndarray:
    """[X, Y, Z, K, M, N, theta_1..N, tip x, y, vx, vy, fin angle, gait phase in [0, 2 pi),
    mean force over the step] of state z (interface.PROPULSION_OUTPUTS)."""
    out = np.empty(18 + int(constants[7]))
    propulsion_output_values_into(out, z, nu_r, mean_force, constants)
    return out


@kernel
def propulsion_output_values_into(out, z, nu_r, mean_force, constants) -> None:
    """`propulsion_output_values` written into `out` (18 + joints)."""
    n = int(constants[7])
    fx, fy, fn, x, y, vx, vy, fin_angle = tail_force(z, nu_r, *unpack_propulsion_constants(constants)[6:])
    out[:] = 0.0
    out[0], out[1], out[5] = fx, fy, fn
    for j in range(n):
        out[6 + j] = z[1 + j]
    out[6 + n], out[7 + n], out[8 + n], out[9 + n], out[10 + n] = x, y, vx, vy, fin_angle
    out[11 + n] = z[0] % (2.0 * math.pi)
    for i in range(6):
        out[12 + n + i] = mean_force[i]


@entry("f8[::1](f8[::1], i8, f8)")
def clipped_rates(z, joints: int, max_rate: float) -> np.ndarray:
    """A copy of state z with the joint rates limited to +-max_rate [rad/s]."""
    z = z.copy()
    clip_rate_into(z[1 + joints:], max_rate)
    return z


@dataclass(frozen=True)
class TailState:
    """What the tail does at one instant (body coordinates)."""
    force: np.ndarray           # [X, Y, Z, K, M, N] on the fish [N, N m]
    tip: tuple[float, float]    # trailing edge position [m]
    tip_velocity: tuple[float, float]  # trailing edge velocity relative to the body [m/s]
    fin_angle: float            # Th_N, fin angle to the centre line [rad]


@dataclass(frozen=True)
class Propulsor:
    """Precomputed propulsion model of one fish; see the module docstring."""
    fish: Fish
    servo: Servo
    shape: GaitShape
    links: np.ndarray
    m_v: float
    constants: np.ndarray = None    # packed for the kernels (pack_propulsion_constants)

    def __post_init__(self) -> None:
        object.__setattr__(self, "constants", pack_propulsion_constants(
            self.shape, self.servo, self.links, self.fish.fin_chord, -self.fish.semi_length, self.m_v))

    @property
    def joints(self) -> int:
        """Number of tail joints N."""
        return len(self.links)

    def initial_state(self) -> np.ndarray:
        """Straight tail at rest, phase 0."""
        return np.zeros(1 + 2 * self.joints)

    def derivative(self, z: np.ndarray, frequency: float, undulation_angle: float, bias: float) -> np.ndarray:
        """z_dot for commanded frequency [Hz], undulation angle [rad] and bias [rad]."""
        return propulsion_derivative(array(z), float(frequency),
                                     self.shape.scale_for(undulation_angle), float(bias), self.constants)

    def project(self, z: np.ndarray) -> np.ndarray:
        """State with the joint rates clipped to the servo rate limit (after a step)."""
        return clipped_rates(array(z), self.joints, self.servo.servo_max_rate)

    def tail_state(self, z: np.ndarray, nu_r: np.ndarray) -> TailState:
        """Force and tail motion for state z and body velocity relative to the water."""
        fx, fy, fn, x, y, vx, vy, fin_angle = tail_state_values(array(z), array(nu_r), self.constants)
        return TailState(np.array([fx, fy, 0.0, 0.0, 0.0, fn]), (x, y), (vx, vy), fin_angle)


def propulsor(fish: Fish, water: Water, servo: Servo, gait: Gait, thrust: Thrust) -> Propulsor:
    """The propulsion model of `fish`."""
    return Propulsor(fish=fish, servo=servo, shape=gait_shape(fish, gait, servo.servo_max_angle),
                     links=np.asarray(fish.link_lengths, dtype=float),
                     m_v=virtual_mass(water.water_density, fish.fin_span, thrust.virtual_mass_coefficient))
