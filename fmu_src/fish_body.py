"""FMU FishBody: the fish's 6-DOF rigid-body dynamics and kinematics (robofish.body)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from robofish.body import body_model, eta_of, initial_state, normalize, relative_velocity
from robofish.integrators import integrate
from robofish.parameters import Fish, InitialState, Water
from robofish_fmi import ETA, FORCES, NU, FishFmu



class FishBody(FishFmu):
    """Fossen 6-DOF model of a prolate-ellipsoid fish with added mass, Coriolis, drag,
    restoring forces and an irrotational current; quaternion attitude, RK4 sub-steps."""

    description = ("RoboFish body: 6-DOF Fossen model (M_RB + M_A, C_RB + C_A, quadratic drag, restoring "
                   "forces, current), quaternion attitude, RK4")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.record_parameters(Fish, Water, InitialState)
        self.parameter("max_substep", 0.005, "longest RK4 sub-step inside a communication step [s]")
        self.inputs([(f"prop_{n}", 0.0, f"{d} from the propulsion [{u}]") for n, d, u in FORCES]
                    + [(f"ctrl_{n}", 0.0, f"{d} from the controller [{u}]") for n, d, u in FORCES]
                    + [(f"current_{c}", 0.0, f"current velocity, {c} [m/s]") for c in ("north", "east", "down")])
        self.outputs([(n, f"{d} [{u}]") for n, d, u in ETA + NU]
                     + [(f"{n}_r", f"{d} relative to the water [{u}]") for n, d, u in NU]
                     + [("speed", "speed over ground [m/s]")])
        self.force_names = [f"{g}_{n}" for g in ("prop", "ctrl") for n, _, _ in FORCES]

    def setup(self):
        if not self.max_substep > 0.0:
            raise ValueError(f"parameter max_substep must be > 0 s, got {self.max_substep!r}")
        self.model = body_model(self.record(Fish), self.record(Water))
        values = dataclasses.astuple(self.record(InitialState))
        self.state = initial_state(np.array(values[:6]), np.array(values[6:]))
        self.publish()

    def current_ned(self):
        return np.array([self.current_north, self.current_east, self.current_down])

    def publish(self):
        current = self.current_ned()
        for (name, _, _), value in zip(ETA, eta_of(self.state)):
            setattr(self, name, float(value))
        for (name, _, _), value, rel in zip(NU, self.state[7:], relative_velocity(self.state, current)):
            setattr(self, name, float(value))
            setattr(self, f"{name}_r", float(rel))
        self.speed = math.sqrt(self.u ** 2 + self.v ** 2 + self.w ** 2)

    def advance(self, current_time, step_size):
        forces = np.array([getattr(self, n) for n in self.force_names])
        tau = forces[:6] + forces[6:]
        current = self.current_ned()
        self.state = integrate(lambda t, x: self.model.derivative(x, tau, current), current_time, self.state,
                               step_size, self.max_substep, normalize)
        self.publish()
