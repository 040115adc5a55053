"""FMU FishCurrent: the ocean current in NED (robofish.current)."""
from __future__ import annotations

import numpy as np

from robofish.current import gauss_markov_step
from robofish.parameters import Current
from robofish_fmi import FishFmu
from robofish_interface import CURRENT_OUTPUTS, INTEGER_PARAMETERS, current_outputs


class FishCurrent(FishFmu):
    """Constant irrotational ocean current with an optional first-order Gauss-Markov speed."""

    description = "RoboFish ocean current: constant, irrotational, optional Gauss-Markov speed (Fossen 2011 ch. 8)"

    STATE = ("rng", "deviation")      # what stepping changes (robofish_fmi: FMU state)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare([], CURRENT_OUTPUTS)
        for name, start, description in INTEGER_PARAMETERS["FishCurrent"]:        # gm_seed
            self.integer_parameter(name, start, description)

    def setup(self):
        self.settings = self.record(Current)
        self.rng = np.random.default_rng(int(self.gm_seed))
        self.deviation = 0.0
        self.publish(current_outputs(self.settings, self.settings.current_speed))

    def advance(self, current_time, step_size):
        s = self.settings
        if s.gm_sigma > 0.0:
            self.deviation = gauss_markov_step(self.deviation, step_size, s.gm_time_constant, s.gm_sigma,
                                               self.rng.standard_normal())
        self.publish(current_outputs(s, max(0.0, s.current_speed + self.deviation)))
