"""FMU FishController: guidance and control for the paper's runs (robofish.controller)."""
from __future__ import annotations

import math

import numpy as np

from robofish.body import body_model
from robofish.controller import MODES, Controller, ControllerSettings
from robofish.parameters import Fish, Water
from robofish_fmi import ETA, FORCES, NU, FishFmu



class FishController(FishFmu):
    """Open loop, turning circle, 20/20 zig-zag, heading hold and 6-DOF tracking."""

    description = "RoboFish controller: open loop, turn, zig-zag, heading hold, 6-DOF PID tracking of eta"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.integer_parameter("mode", 0, "control mode: " + ", ".join(f"{k} {v}" for k, v in MODES.items())
                               + " [1]")
        self.record_parameters(ControllerSettings, Fish, Water)
        self.inputs([(n, 0.0, f"measured {d} [{u}]") for n, d, u in ETA + NU]
                    + [("frequency", 1.0, "commanded tail-beat frequency (passed through) [Hz]"),
                       ("undulation_angle", math.radians(42.0), "commanded undulation angle (passed through) [rad]"),
                       ("bias", 0.0, "commanded bias in open loop (passed through) [rad]")]
                    + [(f"{n}_ref", 1.0 if n == "z" else 0.0, f"reference {d} for tracking and heading hold [{u}]")
                       for n, d, u in ETA])
        self.outputs([("tail_frequency", "tail-beat frequency to the propulsion [Hz]"),
                      ("tail_undulation_angle", "undulation angle to the propulsion [rad]"),
                      ("tail_bias", "tail bias to the propulsion [rad]")]
                     + [(n, f"controller {d} on the body [{u}]") for n, d, u in FORCES]
                     + [(f"e_{n}", f"tracking error of {d}, reference - measured [{u}]") for n, d, u in ETA]
                     + [("heading", "yaw averaged over one tail-beat period, unwrapped [rad]")])

    def setup(self):
        self.law = Controller(int(self.mode), self.record(ControllerSettings),
                              body_model(self.record(Fish), self.record(Water)))
        self.tail_frequency, self.tail_undulation_angle, self.tail_bias = self.frequency, self.undulation_angle, 0.0
        self.heading = self.psi

    def advance(self, current_time, step_size):
        eta = np.array([getattr(self, n) for n, _, _ in ETA])
        nu = np.array([getattr(self, n) for n, _, _ in NU])
        ref = np.array([getattr(self, f"{n}_ref") for n, _, _ in ETA])
        out = self.law.update(current_time, step_size, eta, nu, self.frequency, self.undulation_angle, self.bias, ref)
        self.tail_frequency, self.tail_undulation_angle, self.tail_bias = out.frequency, out.undulation_angle, out.bias
        for (name, _, _), value in zip(FORCES, out.tau):
            setattr(self, name, float(value))
        for (name, _, _), value in zip(ETA, out.error):
            setattr(self, f"e_{name}", float(value))
        self.heading = out.heading
