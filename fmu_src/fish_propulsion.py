"""FMU FishPropulsion: servos, 4-link tail and caudal-fin thrust (robofish.propulsor)."""
from __future__ import annotations

import math

import numpy as np

from robofish.integrators import substeps
from robofish.interface import PROPULSION_INPUTS, PROPULSION_OUTPUTS, propulsion_outputs, propulsion_step
from robofish.parameters import Fish, Gait, Servo, Thrust, Water
from robofish.propulsor import propulsor
from robofish_fmi import FishFmu

INPUTS = tuple(name for name, _, _ in PROPULSION_INPUTS)     # frequency, undulation angle, bias, nu_r
RELATIVE = INPUTS[3:]


class FishPropulsion(FishFmu):
    """Tail drive of the paper's Fig. 5: travelling-wave joint commands, position servos
    with rate and angle limits, N-link tail kinematics and Lighthill's reactive force."""

    description = ("RoboFish propulsion: servo-driven 4-link tail with caudal fin, Lighthill (1971) "
                   "elongated-body reactive force and yaw moment")

    STATE = ("state", "previous_nu_r", "previous_step")      # what stepping changes (robofish_fmi: FMU state)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare(PROPULSION_INPUTS, PROPULSION_OUTPUTS)

    def setup(self):
        self.check_positive("max_substep")
        self.model = propulsor(self.record(Fish), self.record(Water), self.record(Servo), self.record(Gait),
                               self.record(Thrust))
        self.state = self.model.initial_state()      # advanced in place by propulsion_step
        self.outputs = np.empty(len(PROPULSION_OUTPUTS))
        self.previous_nu_r, self.previous_step = self.values(RELATIVE), 0.0
        self.check_gait_commands()
        self.publish(propulsion_outputs(self.model, self.state, self.values(RELATIVE), self.frequency))

    def advance(self, current_time, step_size):
        self.check_gait_commands()
        inputs = self.values(INPUTS)
        propulsion_step(self.state, inputs, self.previous_nu_r, self.previous_step, step_size,
                        substeps(step_size, self.max_substep), self.model.shape.scale_for(self.undulation_angle),
                        self.model.constants, self.outputs)
        self.previous_nu_r, self.previous_step = inputs[3:], step_size
        self.publish(self.outputs.tolist())
