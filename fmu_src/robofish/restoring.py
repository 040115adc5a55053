"""Restoring forces and moments of weight and buoyancy.

Source: paper eqs 20-21, 33-34; Fossen (2011) eq. 4.6 (`gvect`). With the CG at the
origin and the CB a height h above it, r_g = 0 and r_b = [0, 0, -h] (z is down).
Written in vector form from the rotation matrix, which holds at any attitude:
f_g = R^T [0, 0, W], f_b = -R^T [0, 0, B], g = -[f_g + f_b, r_g x f_g + r_b x f_b].
Expanded with Euler angles it is Fossen's gvect, checked against it in the tests.
"""
from __future__ import annotations

import numpy as np

from .kinematics import cross


def restoring_force(rot: np.ndarray, weight: float, buoyancy: float, cb_height: float) -> np.ndarray:
    """g(eta) for body-to-NED rotation `rot`, W and B [N], CB height above the CG [m]."""
    down_body = rot[2, :]          # R^T [0, 0, 1]: the NED down axis in body coordinates
    f_g = weight * down_body
    f_b = -buoyancy * down_body
    r_b = np.array([0.0, 0.0, -cb_height])
    return -np.concatenate((f_g + f_b, cross(r_b, f_b)))
