"""FMU FishBody: the fish's 6-DOF rigid-body dynamics and kinematics (robofish.body)."""
from __future__ import annotations

import dataclasses

import numpy as np

from robofish.body import BODY_LOADS, body_advance, body_model, initial_state
from robofish.integrators import substeps
from robofish.parameters import Fish, InitialState, Water
from robofish_fmi import FishFmu
from robofish_interface import BODY_INPUTS, BODY_OUTPUTS, body_outputs

INPUTS = tuple(name for name, _, _ in BODY_INPUTS)       # 6 + 6 forces, then the NED current
CURRENT_INPUTS = INPUTS[12:]

class FishBody(FishFmu):
    """Fossen 6-DOF model of a prolate-ellipsoid fish with added mass, Coriolis, drag,
    restoring forces and an irrotational current; quaternion attitude, RK4 sub-steps."""

    description = ("RoboFish body: 6-DOF Fossen model (M_RB + M_A, C_RB + C_A, quadratic drag, restoring "
                   "forces, current), quaternion attitude, RK4")

    STATE = ("state",)      # what stepping changes (robofish_fmi: FMU state)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare(BODY_INPUTS, BODY_OUTPUTS)

    def setup(self):
        self.check_positive("max_substep")
        self.model = body_model(self.record(Fish), self.record(Water))
        values = np.array(dataclasses.astuple(self.record(InitialState)))
        self.state = initial_state(values[:6], values[6:])      # advanced in place by body_advance
        self.outputs = np.empty(len(BODY_OUTPUTS))
        self.inputs, self.loads = self.record_of(INPUTS, BODY_LOADS)       # the inputs, and by name
        self.publish(body_outputs(self.state, self.values(CURRENT_INPUTS)))

    def advance(self, current_time, step_size):
        self.fill(INPUTS, self.inputs)
        body_advance(self.state, self.loads, step_size, substeps(step_size, self.max_substep), self.model.constants,
                     self.outputs)
        self.publish(self.outputs.tolist())
