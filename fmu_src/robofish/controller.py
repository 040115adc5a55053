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
from dataclasses import dataclass

import numpy as np

from .body import BodyModel
from .jit import array, entry, kernel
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


# Controller state (Controller.state): the unwrapped yaw, the yaw samples' compensated
# sum, the ring buffer's start and count, the previous heading, the heading hold's
# integral, the zig-zag's start yaw and sign, whether the manoeuvre started, and the
# tracking integral Ki int e (6).
YAW, TOTAL, TOTAL_ERROR, RING_START, RING_COUNT, PREVIOUS, HEADING_INTEGRAL, YAW_START, SIGN, STARTED = range(10)
INTEGRAL = slice(10, 16)
STATE_SIZE = 16
N_LAW_CONSTANTS = 9      # mode and the settings of modes 1-3, then the track constants
OUTPUT_SIZE = 16         # tail frequency, undulation angle, bias, tau (6), error (6), heading


class Controller:
    """Sampled controller; `step` is called once per controller step."""

    def __init__(self, mode: int, settings: ControllerSettings, model: BodyModel) -> None:
        if mode not in MODES:
            raise ValueError(f"parameter mode must be one of {sorted(MODES)} "
                             f"({', '.join(f'{k} {v}' for k, v in MODES.items())}), got {mode}")
        self.mode = mode
        s = settings
        w = np.repeat([s.track_bandwidth, s.track_attitude_bandwidth], 3)
        kp, kd, ki = 3.0 * model.m_total * w * w, 3.0 * model.m_total * w, model.m_total * w ** 3
        self.constants = np.concatenate((
            [mode, s.maneuver_start_time, s.turn_bias, s.zigzag_bias, s.zigzag_threshold, s.heading_kp,
             s.heading_ki, s.heading_kd, s.bias_limit],
            kp, ki, kd, [s.track_integral_limit, model.weight, model.buoyancy, model.fish.cb_height]))
        self.state = np.zeros(STATE_SIZE)
        self.state[SIGN] = 1.0
        self.ring = np.zeros(64)         # the yaw samples of the heading average, grown by `step`
        self.outputs = np.empty(OUTPUT_SIZE)

    @property
    def integral(self) -> np.ndarray:
        """The tracking integral Ki int e [N, N m]."""
        return self.state[INTEGRAL].copy()

    def step(self, t: float, dt: float, inputs: np.ndarray) -> np.ndarray:
        """CONTROLLER_OUTPUTS at time t [s] for a sample period dt [s] from the
        CONTROLLER_INPUTS vector (eta, nu, frequency, undulation angle, bias, eta_ref), in
        the array `outputs` (overwritten by the next step)."""
        inputs = array(inputs)
        if self.mode == 4:
            check_euler_attitude(float(inputs[4]))
        if self.state[RING_COUNT] >= self.ring.size:        # no room for the sample this step adds
            self.ring = _regrown(self.ring, self.state, 2 * self.ring.size)
        control_step(self.state, self.ring, inputs, t, dt, self.constants, self.outputs)
        return self.outputs


def initial_outputs(frequency: float, undulation_angle: float, psi: float) -> list[float]:
    """CONTROLLER_OUTPUTS before the first sample: the commanded gait without bias or
    force, no error, the heading at the initial yaw psi [rad]."""
    return [frequency, undulation_angle, 0.0] + [0.0] * 12 + [psi]


def _regrown(ring: np.ndarray, state: np.ndarray, capacity: int) -> np.ndarray:
    """The ring buffer's samples, oldest first, in a new buffer of `capacity`; the state's
    ring start set to 0."""
    start, count = int(state[RING_START]), int(state[RING_COUNT])
    grown = np.zeros(capacity)
    grown[:count] = np.roll(ring, -start)[:count]
    state[RING_START] = 0.0
    return grown


@kernel
def compensated_add(total: float, error: float, x: float) -> tuple[float, float]:
    """(total + x, accumulated rounding error) by Neumaier's (1974) compensated summation:
    a running sum of thousands of yaw samples added and removed stays within a few ulps."""
    t = total + x
    error += (total - t) + x if abs(total) >= abs(x) else (x - t) + total
    return t, error


@kernel
def tail_beat_heading(state, ring, psi: float, frequency: float, dt: float) -> float:
    """Unwrapped yaw averaged over the last tail-beat period 1/frequency, at most
    MAX_HEADING_WINDOW (a tail at rest or beating slower has no period to average) [rad];
    adds psi [rad] to the samples in the ring buffer and drops those out of the window."""
    count, start, capacity = int(state[RING_COUNT]), int(state[RING_START]), ring.size
    yaw = psi if count == 0 else state[YAW] + wrap_angle(psi - state[YAW])
    state[YAW] = yaw
    ring[(start + count) % capacity] = yaw
    count += 1
    total, compensation = compensated_add(state[TOTAL], state[TOTAL_ERROR], yaw)
    period = 1.0 / frequency if frequency > 1.0 / MAX_HEADING_WINDOW else MAX_HEADING_WINDOW
    window = max(1, int(np.rint(period / dt)))
    while count > window:
        total, compensation = compensated_add(total, compensation, -ring[start])
        start = (start + 1) % capacity
        count -= 1
    state[TOTAL], state[TOTAL_ERROR], state[RING_START], state[RING_COUNT] = total, compensation, start, count
    return (total + compensation) / count


@entry("void(f8[::1], f8[::1], f8[::1], f8, f8, f8[::1], f8[::1])")
def control_step(state, ring, inputs, t: float, dt: float, constants, out) -> None:
    """CONTROLLER_OUTPUTS of one sample at t [s] for a period dt [s] (module docstring)
    into `out` (OUTPUT_SIZE), advancing `state` and `ring` in place (Controller); `constants` is
    Controller.constants."""
    mode, start_time, turn_bias, zigzag_bias, threshold = constants[0], constants[1], constants[2], \
        constants[3], constants[4]
    kp, ki, kd, limit = constants[5], constants[6], constants[7], constants[8]
    first = state[RING_COUNT] == 0.0
    frequency, undulation_angle, bias = inputs[12], inputs[13], inputs[14]
    yaw = tail_beat_heading(state, ring, inputs[5], frequency, dt)
    error = tracking_error(inputs[15:21], inputs[0:6])
    tau = np.zeros(6)
    active = t >= start_time - 1e-9
    if active and state[STARTED] == 0.0:
        state[STARTED], state[YAW_START] = 1.0, yaw
    if mode == 1 and active:
        bias = turn_bias
    elif mode == 2 and active:
        change = yaw - state[YAW_START]
        if state[SIGN] > 0 and change >= threshold:
            state[SIGN] = -1.0
        elif state[SIGN] < 0 and change <= -threshold:
            state[SIGN] = 1.0
        bias = state[SIGN] * zigzag_bias
    elif mode == 3:
        heading_error = wrap_angle(inputs[20] - yaw)
        state[HEADING_INTEGRAL] += heading_error * dt
        rate = 0.0 if first else (yaw - state[PREVIOUS]) / dt
        command = kp * heading_error + ki * state[HEADING_INTEGRAL] - kd * rate
        bias = min(limit, max(-limit, command))
        if abs(command) > limit:      # anti-windup: stop integrating in saturation
            state[HEADING_INTEGRAL] -= heading_error * dt
    elif mode == 4:
        tau, integral = track_force(inputs[0:6], inputs[6:12], error, state[10:16], dt, constants[N_LAW_CONSTANTS:])
        state[10:16] = integral                      # state[INTEGRAL] (numba takes no slice constants)
    state[PREVIOUS] = yaw
    out[0], out[1], out[2] = frequency, undulation_angle, bias
    out[3:9] = tau
    out[9:15] = error
    out[15] = yaw


@kernel
def tracking_error(eta_ref, eta) -> np.ndarray:
    """eta_ref - eta [m, rad], the angle errors wrapped to [-pi, pi)."""
    error = eta_ref - eta
    for i in range(3, 6):
        error[i] = wrap_angle(error[i])
    return error


@kernel
def track_force(eta, nu, error, integral, dt: float, constants) -> tuple[np.ndarray, np.ndarray]:
    """tau = g_hat(eta) + J^T(eta) [Kp e + Ki int e] - Kd nu [N, N m] (Fossen 2011 eq. 12.150)
    and the integral Ki int e advanced by dt [s], each entry limited to +-limit; `constants`
    is [Kp (6), Ki (6), Kd (6), limit, W, B, h_B] (the end of Controller.constants)."""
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
