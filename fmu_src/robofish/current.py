"""Ocean current: a constant, irrotational current in NED with an optional slowly
varying speed.

Sources: paper eqs 38-40 (constant irrotational current, relative velocity
nu_r = nu - nu_c); Fossen (2011) section 8.3: a first-order Gauss-Markov process
V_dot + mu V = w for the speed variation, here with time constant T = 1/mu and
stationary standard deviation sigma, discretised exactly for a step h:
x_{k+1} = exp(-h/T) x_k + sigma sqrt(1 - exp(-2h/T)) n_k, n_k ~ N(0, 1).
"""
from __future__ import annotations

import math

import numpy as np


def current_velocity(speed: float, direction: float, vertical_angle: float) -> np.ndarray:
    """NED current [m/s] flowing toward `direction` (rad from north, clockwise), tilted
    `vertical_angle` rad below the horizontal."""
    horizontal = speed * math.cos(vertical_angle)
    return np.array([horizontal * math.cos(direction), horizontal * math.sin(direction),
                     speed * math.sin(vertical_angle)])


def gauss_markov_step(x: float, h: float, time_constant: float, sigma: float, noise: float) -> float:
    """One exact step of length h [s] of the zero-mean Gauss-Markov speed deviation x [m/s]."""
    decay = math.exp(-h / time_constant)
    return decay * x + sigma * math.sqrt(1.0 - decay * decay) * noise
