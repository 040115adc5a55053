"""Tail kinematics of the N-link tail and the travelling-wave gait that commands it.

Geometry (MODEL.md, paper Figs. 5-6): joint 0 sits at the hull's rear tip x0 = -a on
the centre line; link j of length l_j ends at p_j = p_{j-1} - l_j [cos Th_j, sin Th_j],
Th_j = theta_1 + ... + theta_j (theta_j the relative joint angles, positive about the
body z axis, i.e. tail tip toward port). The caudal fin is rigid on the last link, its
trailing edge at p_N - c [cos Th_N, sin Th_N]; its tangent toward the head is
t = [cos Th_N, sin Th_N]. All in the body's horizontal plane, body coordinates [m].

Gait: the joint commands are theta_j = bias_j + s A_j sin(phase + phi_j). A_j and
phi_j are the first harmonic of the relative link angles of a carangiform travelling
wave y(z, t) = a(z) sin(omega t - 2 pi z / lambda), z in body lengths from the snout,
a(z) = c0 + c1 z + c2 z^2 (Videler & Hess 1984, mackerel; Borazjani & Sotiropoulos
2008), each link laid along the wave's chord. The scale s is chosen so that the
undulation angle, the angle at joint 0 between the centre line and the trailing edge
at its largest excursion (the paper's definition, section III), equals the command.
The bias turns the whole tail about joint 0: a positive bias puts the tail tip to
starboard and turns the fish to starboard (yaw increasing), like a ship's rudder.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from .jit import kernel
from .parameters import Fish, Gait

PHASE_SAMPLES = 256  # phases per cycle when the tip's largest excursion is searched


def tail_points(theta: np.ndarray, links: np.ndarray, fin_chord: float, x0: float) -> tuple[np.ndarray, np.ndarray]:
    """x and y of joint 0, the N link ends and the fin's trailing edge [m]; theta may be
    (N,) or (N, K) for K configurations at once."""
    th_abs = np.cumsum(theta, axis=0)
    seg = np.concatenate((links, [fin_chord])).reshape((-1,) + (1,) * (theta.ndim - 1))
    th_seg = np.concatenate((th_abs, th_abs[-1:]), axis=0)
    dx = -seg * np.cos(th_seg)
    dy = -seg * np.sin(th_seg)
    zero = np.zeros((1,) + theta.shape[1:])
    x = x0 + np.concatenate((zero, np.cumsum(dx, axis=0)), axis=0)
    y = np.concatenate((zero, np.cumsum(dy, axis=0)), axis=0)
    return x, y


@kernel
def tip_kinematics(theta, rate, links, fin_chord: float, x0: float) -> tuple[float, float, float, float, float]:
    """(x, y, vx, vy, fin angle) of the trailing edge [m, m/s, rad] relative to the body,
    in plain float arithmetic (the same chain as `tail_points` and `tip_velocity`)."""
    x, y, vx, vy, heading, heading_rate = x0, 0.0, 0.0, 0.0, 0.0, 0.0
    for th, om, length in zip(theta, rate, links):
        heading += th
        heading_rate += om
        c, s = math.cos(heading), math.sin(heading)
        x, y = x - length * c, y - length * s
        vx, vy = vx + length * heading_rate * s, vy - length * heading_rate * c
    c, s = math.cos(heading), math.sin(heading)
    return (x - fin_chord * c, y - fin_chord * s, vx + fin_chord * heading_rate * s,
            vy - fin_chord * heading_rate * c, heading)


def undulation_angle_of(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Angle at joint 0 between the centre line and the trailing edge [rad] (per column)."""
    return np.arctan2(np.abs(y[-1] - y[0]), x[0] - x[-1])


@dataclass(frozen=True)
class GaitShape:
    """Unit joint amplitudes and phases of the travelling wave, and the table that maps
    the amplitude scale s to the undulation angle it gives (increasing)."""
    amplitudes: tuple[float, ...]      # A_j, largest = 1 [rad per unit scale]
    phases: tuple[float, ...]          # phi_j [rad]
    table_scale: tuple[float, ...]     # s [rad]
    table_angle: tuple[float, ...]     # undulation angle at s [rad]

    def scale_for(self, undulation_angle: float) -> float:
        """Amplitude scale s that gives `undulation_angle` [rad] (saturates at the maximum)."""
        angles, scales = self.table_angle, self.table_scale
        i = bisect.bisect_right(angles, undulation_angle)
        if i == 0:
            return scales[0]
        if i == len(angles):
            return scales[-1]
        w = (undulation_angle - angles[i - 1]) / (angles[i] - angles[i - 1])
        return scales[i - 1] + w * (scales[i] - scales[i - 1])

    def commands(self, phase: float, undulation_angle: float, bias: float) -> np.ndarray:
        """Joint commands theta_j [rad] at gait phase `phase` [rad]."""
        return joint_commands(phase, self.scale_for(undulation_angle), bias, np.array(self.amplitudes),
                              np.array(self.phases))


@kernel
def joint_commands(phase: float, scale: float, bias: float, amplitudes, phases) -> np.ndarray:
    """`joint_command` of every joint [rad]."""
    cmd = np.empty(len(amplitudes))
    for j in range(len(amplitudes)):
        cmd[j] = joint_command(j, phase, scale, bias, amplitudes, phases)
    return cmd


@kernel
def joint_command(j: int, phase: float, scale: float, bias: float, amplitudes, phases) -> float:
    """theta_j = s A_j sin(phase + phi_j), less the bias at the first joint [rad] (module docstring)."""
    command = scale * amplitudes[j] * math.sin(phase + phases[j])
    return command - bias if j == 0 else command


def gait_shape(fish: Fish, gait: Gait, max_joint_angle: float) -> GaitShape:
    """The gait of `fish`: joint amplitudes and phases from the body wave, and the
    scale-to-undulation-angle table up to `max_joint_angle` [rad] per joint."""
    links = np.asarray(fish.link_lengths)
    length = fish.total_length
    stations = (2.0 * fish.semi_length + np.concatenate(([0.0], np.cumsum(links)))) / length
    k = 2.0 * math.pi / gait.wavelength_ratio
    envelope = gait.envelope_c0 + gait.envelope_c1 * stations + gait.envelope_c2 * stations ** 2
    y = envelope * length * np.exp(-1j * k * stations)          # complex lateral amplitude
    th_abs = -np.diff(y) / links                                   # small-angle chord angles
    th_rel = np.diff(np.concatenate(([0.0], th_abs)))
    amplitudes = np.abs(th_rel) / np.abs(th_rel).max()
    phases = np.angle(th_rel)

    phase_grid = np.linspace(0.0, 2.0 * math.pi, PHASE_SAMPLES, endpoint=False)
    wave = amplitudes[:, None] * np.sin(phase_grid[None, :] + phases[:, None])
    scales = np.linspace(0.0, max_joint_angle, 241)
    angles = np.array([undulation_angle_of(*tail_points(s * wave, links, fish.fin_chord, -fish.semi_length)).max()
                       for s in scales])
    rising = np.concatenate(([True], np.diff(angles) > 0.0))
    last = int(np.argmin(rising)) if not rising.all() else len(scales)
    floats = lambda a: tuple(float(v) for v in a)  # noqa: E731
    return GaitShape(floats(amplitudes), floats(phases), floats(scales[:last]), floats(angles[:last]))
