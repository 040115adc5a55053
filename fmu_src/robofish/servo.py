"""Position servo of one tail joint: second-order response with rate and angle limits.

Model (MODEL.md, propulsion): theta_ddot = wn^2 (sat(theta_cmd) - theta) - 2 zeta wn theta_dot,
sat() clips the command to +-max_angle (the angle limit), and the acceleration is
cut to zero while |theta_dot| is at max_rate and pushing past it (the rate limit). A
fixed-step integrator also clips theta_dot to +-max_rate after each step (`clip_rate`).
One entry per joint; angles in rad, rates in rad/s. Plain float arithmetic: numpy on
arrays of four costs more than it saves (about 30 us a call against 3 us).
"""
from __future__ import annotations

import numpy as np

from .parameters import Servo


def servo_acceleration(theta, rate, command, servo: Servo) -> list[float]:
    """theta_ddot [rad/s2] of each joint servo (sequences of floats, one per joint)."""
    wn = servo.servo_natural_frequency
    wn2, damping = wn * wn, 2.0 * servo.servo_damping_ratio * wn
    limit, max_rate = servo.servo_max_angle, servo.servo_max_rate
    out = []
    for th, om, cmd in zip(theta, rate, command):
        acc = wn2 * (min(limit, max(-limit, cmd)) - th) - damping * om
        if (om >= max_rate and acc > 0.0) or (om <= -max_rate and acc < 0.0):
            acc = 0.0
        out.append(acc)
    return out


def clip_rate(rate: np.ndarray, servo: Servo) -> np.ndarray:
    """Joint rates limited to +-max_rate [rad/s]."""
    return np.clip(rate, -servo.servo_max_rate, servo.servo_max_rate)
