"""Guidance and control laws for the paper's closed-loop runs (section IV).

Modes (integer `mode`):
- 0 open loop: tail frequency, undulation angle and bias pass through from the inputs.
- 1 turn: from `maneuver_start_time` on, a constant bias `turn_bias` (turning circle).
- 2 zig-zag: from `maneuver_start_time` on, bias +zigzag_bias until the heading change
  reaches +zigzag_threshold, then -zigzag_bias until -zigzag_threshold, and so on
  (paper section IV.D; IMO MSC.137(76) zig-zag test, the bias playing the rudder).
- 3 heading hold: PID on the heading error (D on the heading's rate), output as bias,
  limited to +-bias_limit.
The heading of modes 2 and 3 is the yaw averaged over one tail-beat period (a moving
average of the unwrapped yaw): the tail's recoil swings the yaw at the tail-beat
frequency by several degrees, which is no change of course.
- 4 track: 6-DOF PID on the error of eta against eta_ref with integral action and a
  restoring-force feed-forward from the estimated weight, buoyancy and CB height,
  output as generalized body forces (Fossen 2011 section 12.2.5, eq. 12.150:
  tau = g_hat(eta) + J^T(eta) [Kp e + Ki int e] - Kd nu, e = eta_ref - eta). The
  gains place a triple pole at -omega_b per DOF for the estimated inertia m_i of
  M_RB + M_A: Kp = 3 m_i omega_b^2, Kd = 3 m_i omega_b, Ki = m_i omega_b^3, with one
  omega_b for translation and a higher one for attitude: in a current the hull's Munk
  moment (m_A2 - m_A1) u_r v_r is a negative yaw stiffness that a slow loop cannot hold.
  The paper's trajectory test runs "without knowledge of the current but with an
  estimation of the restoring parameters": the current is left to the integrator.
Angles in rad, yaw error wrapped to [-pi, pi); yaw is unwrapped internally.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .body import BodyModel
from .jit import array, entry
from .kinematics import check_euler_attitude, euler_rate_entries, euler_rotation_entries, to_body, wrap_angle
from .parameters import Checked, spec
from .restoring import restoring_force

MAX_HEADING_WINDOW = 10.0     # s: the longest yaw average (a 0.1 Hz tail beat)
MODES = {0: "open loop", 1: "turn", 2: "zig-zag", 3: "heading hold", 4: "track"}


@dataclass(frozen=True)
class ControllerSettings(Checked):
    """Settings of the control laws (see the module docstring)."""
    maneuver_start_time: float = spec(5.0, "s", "time at which a turn or zig-zag starts", lo=0.0, lo_open=False)
    turn_bias: float = spec(math.radians(20.0), "rad", "bias of the turning circle (positive turns to starboard)",
                            lo=-math.pi / 2, hi=math.pi / 2)
    zigzag_bias: float = spec(math.radians(20.0), "rad", "bias magnitude of the zig-zag", lo=0.0,
                              hi=math.pi / 2)
    zigzag_threshold: float = spec(math.radians(20.0), "rad", "yaw change that reverses the zig-zag bias",
                                   lo=0.0, hi=math.pi)
    heading_kp: float = spec(1.0, "1", "heading hold: bias per rad of yaw error", lo=0.0, lo_open=False)
    heading_ki: float = spec(0.05, "1/s", "heading hold: bias per rad s of integrated yaw error",
                             lo=0.0, lo_open=False)
    heading_kd: float = spec(0.5, "s", "heading hold: bias per rad/s of heading rate", lo=0.0, lo_open=False)
    bias_limit: float = spec(math.radians(30.0), "rad", "largest bias the heading hold commands", lo=0.0,
                             hi=math.pi / 2)
    track_bandwidth: float = spec(0.8, "rad/s", "track: closed-loop pole omega_b of x, y, z", lo=0.0)
    track_attitude_bandwidth: float = spec(3.0, "rad/s", "track: closed-loop pole omega_b of phi, theta, psi",
                                           lo=0.0)
    track_integral_limit: float = spec(5.0, "N", "track: largest integral force (N) or moment (N m) per DOF",
                                       lo=0.0)


@dataclass
class ControlOutput:
    """What the controller commands at one sample."""
    frequency: float            # tail-beat frequency [Hz]
    undulation_angle: float     # [rad]
    bias: float                 # [rad]
    tau: np.ndarray             # generalized body force [N, N m]
    error: np.ndarray           # eta_ref - eta [m, rad]
    heading: float              # tail-beat-averaged unwrapped yaw [rad]


class Controller:
    """Sampled controller; `update` is called once per controller step."""

    def __init__(self, mode: int, settings: ControllerSettings, model: BodyModel) -> None:
        if mode not in MODES:
            raise ValueError(f"parameter mode must be one of {sorted(MODES)} "
                             f"({', '.join(f'{k} {v}' for k, v in MODES.items())}), got {mode}")
        self.mode = mode
        self.settings = settings
        self.model = model
        w = np.repeat([settings.track_bandwidth, settings.track_attitude_bandwidth], 3)
        self.kp = 3.0 * model.m_total * w * w
        self.kd = 3.0 * model.m_total * w
        self.ki = model.m_total * w ** 3
        self.track_constants = np.concatenate((self.kp, self.ki, self.kd, [
            settings.track_integral_limit, model.weight, model.buoyancy, model.fish.cb_height]))
        self.yaw_samples: deque[float] = deque()
        self.yaw_total = self.yaw_total_error = 0.0      # sum of yaw_samples and its rounding error
        self.previous_heading: float | None = None
        self.integral = np.zeros(6)
        self.heading_integral = 0.0
        self.yaw: float | None = None       # unwrapped yaw [rad]
        self.yaw_start = 0.0
        self.zigzag_sign = 1.0
        self.started = False

    def _heading(self, psi: float, frequency: float, dt: float) -> float:
        """Unwrapped yaw averaged over the last tail-beat period 1/frequency, at most
        MAX_HEADING_WINDOW (a tail at rest or beating slower has no period to average) [rad]."""
        self.yaw = psi if self.yaw is None else self.yaw + wrap_angle(psi - self.yaw)
        samples = self.yaw_samples
        samples.append(self.yaw)
        total, compensation = _compensated_add(self.yaw_total, self.yaw_total_error, self.yaw)
        period = 1.0 / frequency if frequency > 1.0 / MAX_HEADING_WINDOW else MAX_HEADING_WINDOW
        window = max(1, round(period / dt))
        while len(samples) > window:
            total, compensation = _compensated_add(total, compensation, -samples.popleft())
        self.yaw_total, self.yaw_total_error = total, compensation
        return (total + compensation) / len(samples)

    def update(self, t: float, dt: float, eta: np.ndarray, nu: np.ndarray, frequency: float,
               undulation_angle: float, bias: float, eta_ref: np.ndarray) -> ControlOutput:
        """Commands at time t [s] for a sample period dt [s]."""
        s = self.settings
        eta, nu, eta_ref = array(eta), array(nu), array(eta_ref)
        yaw = self._heading(float(eta[5]), frequency, dt)
        error = tracking_error(eta_ref, eta)
        tau = np.zeros(6)
        active = t >= s.maneuver_start_time - 1e-9
        if active and not self.started:
            self.started, self.yaw_start = True, yaw
        if self.mode == 1 and active:
            bias = s.turn_bias
        elif self.mode == 2 and active:
            change = yaw - self.yaw_start
            if self.zigzag_sign > 0 and change >= s.zigzag_threshold:
                self.zigzag_sign = -1.0
            elif self.zigzag_sign < 0 and change <= -s.zigzag_threshold:
                self.zigzag_sign = 1.0
            bias = self.zigzag_sign * s.zigzag_bias
        elif self.mode == 3:
            heading_error = wrap_angle(float(eta_ref[5]) - yaw)
            self.heading_integral += heading_error * dt
            rate = (yaw - self.previous_heading) / dt if self.previous_heading is not None else 0.0
            command = s.heading_kp * heading_error + s.heading_ki * self.heading_integral - s.heading_kd * rate
            bias = min(s.bias_limit, max(-s.bias_limit, command))
            if abs(command) > s.bias_limit:      # anti-windup: stop integrating in saturation
                self.heading_integral -= heading_error * dt
        elif self.mode == 4:
            tau = self._track(eta, nu, error, dt)
        self.previous_heading = yaw
        return ControlOutput(frequency, undulation_angle, bias, tau, error, yaw)

    def _track(self, eta: np.ndarray, nu: np.ndarray, error: np.ndarray, dt: float) -> np.ndarray:
        """6-DOF PID with restoring feed-forward (module docstring)."""
        check_euler_attitude(float(eta[4]))
        tau, self.integral = track_force(eta, nu, error, self.integral, dt, self.track_constants)
        return tau


def _compensated_add(total: float, error: float, x: float) -> tuple[float, float]:
    """(total + x, accumulated rounding error) by Neumaier's (1974) compensated summation:
    a running sum of thousands of yaw samples added and removed stays within a few ulps."""
    t = total + x
    error += (total - t) + x if abs(total) >= abs(x) else (x - t) + total
    return t, error


@entry("f8[::1](f8[::1], f8[::1])")
def tracking_error(eta_ref, eta) -> np.ndarray:
    """eta_ref - eta [m, rad], the angle errors wrapped to [-pi, pi)."""
    error = eta_ref - eta
    for i in range(3, 6):
        error[i] = wrap_angle(error[i])
    return error


@entry("Tuple((f8[::1], f8[::1]))(f8[::1], f8[::1], f8[::1], f8[::1], f8, f8[::1])")
def track_force(eta, nu, error, integral, dt: float, constants) -> tuple[np.ndarray, np.ndarray]:
    """tau = g_hat(eta) + J^T(eta) [Kp e + Ki int e] - Kd nu [N, N m] (Fossen 2011 eq. 12.150)
    and the integral Ki int e advanced by dt [s], each entry limited to +-limit; `constants`
    is [Kp (6), Ki (6), Kd (6), limit, W, B, h_B] (Controller.track_constants)."""
    kp, ki, kd = constants[0:6], constants[6:12], constants[12:18]
    limit, weight, buoyancy, cb_height = constants[18], constants[19], constants[20], constants[21]
    new_integral = np.empty(6)
    for i in range(6):
        new_integral[i] = min(limit, max(-limit, integral[i] + ki[i] * error[i] * dt))
    pid = kp * error + new_integral
    rot = euler_rotation_entries(eta[3], eta[4], eta[5])
    rate = euler_rate_entries(eta[3], eta[4])
    tau = np.empty(6)
    tau[0], tau[1], tau[2] = to_body(rot, pid[:3])                   # R^T
    for i in range(3):                                                # T^T
        tau[3 + i] = rate[i] * pid[3] + rate[3 + i] * pid[4] + rate[6 + i] * pid[5]
    g_hat = restoring_force((rot[6], rot[7], rot[8]), weight, buoyancy, cb_height)
    for i in range(6):
        tau[i] += g_hat[i] - kd[i] * nu[i]
    return tau, new_integral
