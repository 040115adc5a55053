"""Position servo of one tail joint: second-order response with rate and angle limits.

Model (a second-order position servo): theta_ddot = wn^2 (sat(theta_cmd) - theta) - 2 zeta wn theta_dot,
sat() clips the command to +-max_angle (the angle limit), and the acceleration is
cut to zero while |theta_dot| is at max_rate and pushing past it (the rate limit). A
fixed-step integrator also clips theta_dot to +-max_rate after each step (`clip_rate_into`).
One entry per joint; angles in rad, rates in rad/s. A loop over the joints, not numpy
on arrays of four (about 30 us a call against 3 us in Python; compiled either way).
"""
from __future__ import annotations

import numpy as np

from .kernels import kernel
from .parameters import Servo


@kernel
def joint_acceleration(theta: float, rate: float, command: float, natural_frequency: float, damping_ratio: float,
                       max_angle: float, max_rate: float) -> float:
    """theta_ddot [rad/s2] of one joint servo at angle theta [rad] and rate [rad/s], for the
    servo's natural frequency [rad/s], damping ratio [1], angle limit [rad] and rate limit [rad/s]."""
    acceleration = (natural_frequency * natural_frequency * (min(max_angle, max(-max_angle, command)) - theta)
                    - 2.0 * damping_ratio * natural_frequency * rate)
    if (rate >= max_rate and acceleration > 0.0) or (rate <= -max_rate and acceleration < 0.0):
        return 0.0
    return acceleration


@kernel
def servo_acceleration(theta, rate, command, natural_frequency: float, damping_ratio: float, max_angle: float,
                       max_rate: float) -> np.ndarray:
    """`joint_acceleration` of each joint (sequences of floats, one per joint) [rad/s2]."""
    out = np.empty(len(theta))
    for j in range(len(theta)):
        out[j] = joint_acceleration(theta[j], rate[j], command[j], natural_frequency, damping_ratio, max_angle,
                                    max_rate)
    return out


def servo_constants(servo: Servo) -> tuple[float, float, float, float]:
    """The arguments of `servo_acceleration` after the command, from a Servo record."""
    return (servo.servo_natural_frequency, servo.servo_damping_ratio, servo.servo_max_angle,
            servo.servo_max_rate)


@kernel
def clip_rate_into(rate: np.ndarray, max_rate: float) -> None:
    """Limit the joint rates to +-max_rate [rad/s], in place."""
    for j in range(len(rate)):
        rate[j] = min(max_rate, max(-max_rate, rate[j]))
