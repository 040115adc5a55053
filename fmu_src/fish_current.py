"""FMU FishCurrent: the ocean current in NED (robofish.current)."""
from __future__ import annotations

import numpy as np

from robofish.current import current_velocity, gauss_markov_step
from robofish.parameters import Current
from robofish_fmi import FishFmu


class FishCurrent(FishFmu):
    """Constant irrotational ocean current with an optional first-order Gauss-Markov speed."""

    description = "RoboFish ocean current: constant, irrotational, optional Gauss-Markov speed (Fossen 2011 ch. 8)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.record_parameters(Current)
        self.integer_parameter("gm_seed", 0, "seed of the Gauss-Markov noise [1]")
        self.outputs([("current_north", "current velocity, north [m/s]"),
                      ("current_east", "current velocity, east [m/s]"),
                      ("current_down", "current velocity, down [m/s]"),
                      ("current_speed_now", "current speed at this instant [m/s]")])

    def setup(self):
        self.settings = self.record(Current)
        self.rng = np.random.default_rng(int(self.gm_seed))
        self.deviation = 0.0
        self.publish()

    def publish(self):
        s = self.settings
        self.current_speed_now = max(0.0, s.current_speed + self.deviation)
        self.current_north, self.current_east, self.current_down = current_velocity(
            self.current_speed_now, s.current_direction, s.current_vertical_angle)

    def advance(self, current_time, step_size):
        s = self.settings
        if s.gm_sigma > 0.0:
            self.deviation = gauss_markov_step(self.deviation, step_size, s.gm_time_constant, s.gm_sigma,
                                               self.rng.standard_normal())
        self.publish()
