"""FMU FishBody: the fish's 6-DOF rigid-body dynamics and kinematics (robofish.body)."""
from __future__ import annotations


from robofish.body import BODY_LOADS, body_advance
from robofish_fmi import FishFmu
from robofish_interface import BODY, body_outputs

INPUTS = BODY.names("input")       # 6 + 6 forces, the NED current, the tail's added mass
CURRENT_INPUTS = INPUTS[12:15]


class FishBody(FishFmu):
    """Fossen 6-DOF model of a prolate-ellipsoid fish with added mass, Coriolis, drag,
    restoring forces and an irrotational current; quaternion attitude, RK4 sub-steps."""

    SPEC = BODY
    description = BODY.description
    STATE = ("state",)      # what stepping changes (robofish_fmi: FMU state)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare(BODY.variables)

    def setup(self):
        built = BODY.build(self.settings())
        self.model, self.state = built.model, built.state       # the state advanced in place by body_advance
        self.outputs = self.output_array()      # written in place by the kernel
        self.inputs, self.loads = self.record_of(INPUTS, BODY_LOADS)       # the inputs, and by name
        self.publish(body_outputs(self.state, self.values(CURRENT_INPUTS)))

    def advance(self, current_time, step_size):
        self.fill(INPUTS, self.inputs)
        body_advance(self.state, self.loads, step_size, self.substeps(step_size), self.model.constants,
                     self.outputs)
        self.publish(self.outputs)
