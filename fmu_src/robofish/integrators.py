"""Fixed-step integration: classical fourth-order Runge-Kutta (Hairer, Norsett & Wanner,
Solving ODEs I, II.1), a communication step split into equal sub-steps no longer than
`max_substep`.

`rk4_step` and `integrate` take any derivative function (tests, studies); the FMUs'
compiled steps (body.body_advance, propulsor.propulsion_integrate) take their first
stage's derivative themselves and `rk4_finish` the step in place, which does the same
arithmetic in the same order without allocating.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .kernels import kernel

Derivative = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(f: Derivative, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One RK4 step of length h [s] from state x at time t."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def substeps(h: float, max_substep: float) -> int:
    """Number of equal sub-steps of at most `max_substep` in a step h (at least 1)."""
    return max(1, math.ceil(h / max_substep - 1e-9))


def integrate(f: Derivative, t: float, x: np.ndarray, h: float, max_substep: float,
              after_step: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """x(t + h) by RK4 sub-steps; `after_step` (e.g. a projection) runs after each."""
    n = substeps(h, max_substep)
    dt = h / n
    for k in range(n):
        x = rk4_step(f, t + k * dt, x, dt)
        if after_step is not None:
            x = after_step(x)
    return x


@kernel
def rk4_stage(out: np.ndarray, x: np.ndarray, k: np.ndarray, h: float) -> None:
    """out = x + h k (the argument of the next RK4 stage), in place."""
    for i in range(len(x)):
        out[i] = x[i] + h * k[i]


@kernel
def rk4_finish(derivative, x, args, k1, k2, k3, k4, stage, dt: float) -> None:
    """Complete an RK4 step of length dt from x, in place, for x' = `derivative`(out, x,
    *args) (a kernel writing into out) whose first stage k1 = x'(x) is computed; k2, k3,
    k4 and stage are scratch arrays of x's size."""
    rk4_stage(stage, x, k1, 0.5 * dt)
    derivative(k2, stage, *args)
    rk4_stage(stage, x, k2, 0.5 * dt)
    derivative(k3, stage, *args)
    rk4_stage(stage, x, k3, dt)
    derivative(k4, stage, *args)
    rk4_update(x, k1, k2, k3, k4, dt)


@kernel
def rk4_update(x: np.ndarray, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray, k4: np.ndarray, h: float) -> None:
    """x += h/6 (k1 + 2 k2 + 2 k3 + k4), in place."""
    factor = h / 6.0
    for i in range(len(x)):
        x[i] += factor * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
