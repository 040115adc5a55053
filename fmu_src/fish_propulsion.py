"""FMU FishPropulsion: servos, 4-link tail and caudal-fin thrust (robofish.propulsor)."""
from __future__ import annotations

import math

import numpy as np

from robofish.integrators import integrate
from robofish.parameters import Fish, Gait, Servo, Thrust, Water
from robofish.propulsor import propulsor
from robofish_fmi import FORCES, FishFmu

JOINTS = len(Fish().link_lengths)
PLANAR = " (zero: the tail moves in the body's x-y plane)"
RELATIVE = [("u_r", "m/s"), ("v_r", "m/s"), ("w_r", "m/s"), ("p_r", "rad/s"), ("q_r", "rad/s"), ("r_r", "rad/s")]


class FishPropulsion(FishFmu):
    """Tail drive of the paper's Fig. 5: travelling-wave joint commands, position servos
    with rate and angle limits, N-link tail kinematics and Lighthill's reactive force."""

    description = ("RoboFish propulsion: servo-driven 4-link tail with caudal fin, Lighthill (1971) "
                   "elongated-body reactive force and yaw moment")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.record_parameters(Fish, Water, Servo, Gait, Thrust)
        self.parameter("max_substep", 0.002, "longest RK4 sub-step of the servo dynamics [s]")
        self.inputs([("frequency", 1.0, "tail-beat frequency [Hz]"),
                     ("undulation_angle", math.radians(42.0),
                      "undulation angle, centre line to tail tip at its largest excursion [rad]"),
                     ("bias", 0.0, "tail centre-line bias, positive turns to starboard [rad]")]
                    + [(n, 0.0, f"body velocity relative to the water, {n[0]} [{u}]") for n, u in RELATIVE])
        self.outputs([(n, f"{d} on the body{PLANAR if n in 'ZKM' else ''} [{u}]") for n, d, u in FORCES]
                     + [(f"theta_{j}", f"tail joint {j} angle, positive about body z [rad]")
                        for j in range(1, JOINTS + 1)]
                     + [("tip_x", "trailing edge x in the body frame [m]"),
                        ("tip_y", "trailing edge y in the body frame [m]"),
                        ("tip_vx", "trailing edge x velocity relative to the body [m/s]"),
                        ("tip_vy", "trailing edge y velocity relative to the body [m/s]"),
                        ("fin_angle", "caudal fin angle to the body centre line [rad]"),
                        ("gait_phase", "gait phase, wrapped to [0, 2 pi) [rad]")])

    def setup(self):
        if not self.max_substep > 0.0:
            raise ValueError(f"parameter max_substep must be > 0 s, got {self.max_substep!r}")
        self.model = propulsor(self.record(Fish), self.record(Water), self.record(Servo), self.record(Gait),
                               self.record(Thrust))
        self.state = self.model.initial_state()
        self.check_commands()
        self.publish()

    def check_commands(self):
        if not (math.isfinite(self.frequency) and self.frequency >= 0.0):
            raise ValueError(f"input frequency must be >= 0 Hz, got {self.frequency!r}")
        if not 0.0 <= self.undulation_angle < math.pi / 2:
            raise ValueError(f"input undulation_angle must be in [0, pi/2) rad, got {self.undulation_angle!r}")

    def nu_r(self):
        return np.array([getattr(self, n) for n, _ in RELATIVE])

    def publish(self):
        tail = self.model.tail_state(self.state, self.nu_r())
        for (name, _, _), value in zip(FORCES, tail.force):
            setattr(self, name, float(value))
        for j in range(JOINTS):
            setattr(self, f"theta_{j + 1}", float(self.state[1 + j]))
        self.tip_x, self.tip_y = tail.tip
        self.tip_vx, self.tip_vy = tail.tip_velocity
        self.fin_angle = tail.fin_angle
        self.gait_phase = float(self.state[0] % (2.0 * math.pi))

    def advance(self, current_time, step_size):
        self.check_commands()
        f, angle, bias = self.frequency, self.undulation_angle, self.bias
        self.state = integrate(lambda t, z: self.model.derivative(z, f, angle, bias), current_time, self.state,
                               step_size, self.max_substep, self.model.project)
        self.publish()
