"""FMU FishPropulsion: servos, 4-link tail and caudal-fin thrust (robofish.propulsor)."""
from __future__ import annotations


from robofish.propulsor import PROPULSION_COMMANDS, propulsion_advance
from robofish_fmi import FishFmu
from robofish_interface import PROPULSION, propulsion_outputs

INPUTS = PROPULSION.names("input")     # frequency, undulation angle, bias, fins, nu_r
RELATIVE = INPUTS[INPUTS.index("u_r"):]


class FishPropulsion(FishFmu):
    """Tail drive of the paper's Fig. 5: travelling-wave joint commands, position servos
    with rate and angle limits, N-link tail kinematics and Lighthill's reactive force.
    Over a step, the body velocity it is given is extrapolated from the previous step's
    (`previous_nu_r`, taken `previous_step` [s] before; not on the first step): the tail's
    force depends on it, and the body's answer to that force comes only at the next
    communication point."""

    SPEC = PROPULSION
    description = PROPULSION.description
    STATE = ("state", "previous_nu_r", "previous_step")      # what stepping changes (robofish_fmi: FMU state)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare(PROPULSION.variables)

    def setup(self):
        self.model = PROPULSION.build(self.settings())
        self.state = self.model.initial_state()      # advanced in place by propulsion_advance
        self.outputs = self.output_array()      # written in place by the kernel
        self.inputs, self.commands = self.record_of(INPUTS, PROPULSION_COMMANDS)     # the inputs, and by name
        self.previous_nu_r, self.previous_step = self.values(RELATIVE), 0.0
        self.publish(propulsion_outputs(self.model, self.state, self.values(RELATIVE), self.frequency))

    def advance(self, current_time, step_size):
        self.check_inputs()
        self.fill(INPUTS, self.inputs)
        propulsion_advance(self.state, self.commands, self.previous_nu_r, self.previous_step, step_size,
                           self.substeps(step_size), self.model.shape.scale_for(self.undulation_angle),
                           self.model.constants, self.outputs)
        self.previous_nu_r[:] = self.inputs[-len(RELATIVE):]       # in place: no new array a step
        self.previous_step = step_size
        self.publish(self.outputs)
