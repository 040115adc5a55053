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

from .integrators import rk4_step, substeps
from .lighthill import reactive_force, virtual_mass
from .parameters import Fish, Gait, Servo, Thrust, Water
from .servo import clip_rate, servo_acceleration
from .tail import GaitShape, gait_shape, tip_kinematics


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
    link_list: tuple[float, ...]
    m_v: float

    @property
    def joints(self) -> int:
        """Number of tail joints N."""
        return len(self.links)

    def initial_state(self) -> np.ndarray:
        """Straight tail at rest, phase 0."""
        return np.zeros(1 + 2 * self.joints)

    def derivative(self, z: np.ndarray, frequency: float, undulation_angle: float, bias: float) -> np.ndarray:
        """z_dot for commanded frequency [Hz], undulation angle [rad] and bias [rad]."""
        n = self.joints
        values = z.tolist()
        theta, rate = values[1:1 + n], values[1 + n:]
        command = self.shape.commands(values[0], undulation_angle, bias)
        return np.array([2.0 * math.pi * frequency, *rate, *servo_acceleration(theta, rate, command, self.servo)])

    def project(self, z: np.ndarray) -> np.ndarray:
        """State with the joint rates clipped to the servo rate limit (after a step)."""
        z = z.copy()
        z[1 + self.joints:] = clip_rate(z[1 + self.joints:], self.servo)
        return z

    def tail_state(self, z: np.ndarray, nu_r: np.ndarray) -> TailState:
        """Force and tail motion for state z and body velocity relative to the water."""
        n = self.joints
        values = z.tolist()
        x, y, vx, vy, fin_angle = tip_kinematics(values[1:1 + n], values[1 + n:], self.link_list,
                                                 self.fish.fin_chord, -self.fish.semi_length)
        u, v, r = float(nu_r[0]), float(nu_r[1]), float(nu_r[5])
        fx, fy = reactive_force(self.m_v, (math.cos(fin_angle), math.sin(fin_angle)), (u - r * y + vx, v + r * x + vy))
        force = np.array([fx, fy, 0.0, 0.0, 0.0, x * fy - y * fx])
        return TailState(force, (x, y), (vx, vy), fin_angle)


def advance_with_mean_force(model: Propulsor, z: np.ndarray, h: float, max_substep: float, frequency: float,
                            undulation_angle: float, bias: float, nu_r: np.ndarray,
                            nu_r_rate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """State after a step h [s] by RK4 sub-steps, and the force averaged over the step by
    the trapezoidal rule on the sub-step ends [N, N m]: the step's impulse divided by h,
    which a body held at constant force over the step then receives exactly. The body
    velocity nu_r is extrapolated over the step with `nu_r_rate` [per s] when given."""
    n = substeps(h, max_substep)
    dt = h / n
    rate = np.zeros(6) if nu_r_rate is None else nu_r_rate
    f = lambda t, s: model.derivative(s, frequency, undulation_angle, bias)  # noqa: E731
    force = model.tail_state(z, nu_r).force
    total = 0.5 * force
    for k in range(n):
        z = model.project(rk4_step(f, k * dt, z, dt))
        force = model.tail_state(z, nu_r + rate * ((k + 1) * dt)).force
        total = total + (force if k < n - 1 else 0.5 * force)
    return z, total / n


def propulsor(fish: Fish, water: Water, servo: Servo, gait: Gait, thrust: Thrust) -> Propulsor:
    """The propulsion model of `fish`."""
    return Propulsor(fish=fish, servo=servo, shape=gait_shape(fish, gait, servo.servo_max_angle),
                     links=np.asarray(fish.link_lengths, dtype=float), link_list=tuple(fish.link_lengths),
                     m_v=virtual_mass(water.water_density, fish.fin_span, thrust.virtual_mass_coefficient))
