"""Position servo of one tail joint: second-order response with rate and angle limits.

Model (MODEL.md, propulsion): theta_ddot = wn^2 (sat(theta_cmd) - theta) - 2 zeta wn theta_dot,
sat() clips the command to +-max_angle (the angle limit), and the acceleration is
cut to zero while |theta_dot| is at max_rate and pushing past it (the rate limit). A
fixed-step integrator also clips theta_dot to +-max_rate after each step (`clip_rate`).
All arrays hold one entry per joint; angles in rad, rates in rad/s.
"""
from __future__ import annotations

import numpy as np

from .parameters import Servo


def servo_acceleration(theta: np.ndarray, rate: np.ndarray, command: np.ndarray, servo: Servo) -> np.ndarray:
    """theta_ddot [rad/s2] of each joint servo."""
    wn = servo.servo_natural_frequency
    target = np.clip(command, -servo.servo_max_angle, servo.servo_max_angle)
    acc = wn * wn * (target - theta) - 2.0 * servo.servo_damping_ratio * wn * rate
    at_limit = ((rate >= servo.servo_max_rate) & (acc > 0.0)) | ((rate <= -servo.servo_max_rate) & (acc < 0.0))
    return np.where(at_limit, 0.0, acc)


def clip_rate(rate: np.ndarray, servo: Servo) -> np.ndarray:
    """Joint rates limited to +-max_rate [rad/s]."""
    return np.clip(rate, -servo.servo_max_rate, servo.servo_max_rate)
