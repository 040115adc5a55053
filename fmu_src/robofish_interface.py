"""The four components' specs, outside the physics: each FMU (FishBody, FishPropulsion,
FishCurrent, FishController) declared once, as data. A `Component` holds its variables
(causality, type, SI unit, start, range, description, in the order the FMU registers
them), the parameter records it fills, its communication step and how its model is built
from the variables' values. The FMU adapter (robofish_fmi) registers exactly these
variables with their units and ranges, the builder writes them into each model
description, the orchestrator's monolithic reference builds the same models from them,
and `orchestrator info`, the GUI and the SSP writer read them. An FMU's input vector, in
the order of its spec, is viewed as the record its physics step reads by name
(FishBody's inputs as body.BODY_LOADS, FishPropulsion's as propulsor.PROPULSION_COMMANDS,
FishController's as controller.CONTROLLER_INPUTS; `fills` checks the order here).
No pythonfmu: the orchestrator imports it too.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from collections.abc import Callable
from typing import Any

import numpy as np

from robofish.body import BODY_LOADS, body_model, body_output_values, initial_state
from robofish.controller import CONTROLLER_INPUTS as CONTROLLER_INPUTS_RECORD, DEPTH_MODES, MODES
from robofish.controller import OUTPUT_SIZE as CONTROLLER_OUTPUT_SIZE, Controller, ControllerSettings
from robofish.controller import initial_outputs, parse_waypoints
from robofish.current import current_velocity, gauss_markov_step
from robofish.parameters import Current, Fish, Gait, InitialState, Servo, Thrust, Water, flatten, out_of_range
from robofish.parameters import unflatten
from robofish.propulsor import PROPULSION_COMMANDS, Propulsor, propulsion_output_values, propulsor


@dataclass(frozen=True)
class Variable:
    """One variable of a component, as its model description states it (the fields fmpy's
    ScalarVariable has, so that the orchestrator reads either alike). FMI's min and max
    are inclusive: a bound the rule excludes (`min_open`, `max_open`: a step > 0 s, an
    angle < pi/2 rad) is written as the bound, and the FMU refuses the bound itself."""
    name: str
    causality: str                       # "parameter" (fixed), "input" or "output"
    type: str = "Real"                   # "Real", "Integer" or "String"
    unit: str | None = None              # SI; "1" for a pure number; None for a String
    start: float | int | str | None = None     # None for an output
    description: str = ""
    min: float | int | None = None
    max: float | int | None = None
    min_open: bool = False
    max_open: bool = False

    def refusal(self, value: float) -> str | None:
        """'parameter max_substep must be > 0 s, got 0.0' for a value outside the range,
        None inside (the one wording of every range check: robofish.parameters)."""
        wanted = out_of_range(float(value), self.min, self.max, self.min_open, self.max_open, self.unit)
        return None if wanted is None else f"{self.causality} {self.name} must be {wanted}, got {value!r}"

    def closed_range(self) -> tuple[float, float]:
        """(lo, hi) such that lo <= value <= hi exactly when `refusal(value)` is None, for
        a float: an open bound moved to the next float inside, a missing one at the
        largest finite float (so that infinities and NaN fall outside, as they do there)."""
        lo = -sys.float_info.max if self.min is None else float(self.min)
        hi = sys.float_info.max if self.max is None else float(self.max)
        return (math.nextafter(lo, math.inf) if self.min_open else lo,
                math.nextafter(hi, -math.inf) if self.max_open else hi)


@dataclass(frozen=True)
class Component:
    """One FMU, declared once (module docstring). `build` makes its model from the values
    of its parameters and inputs by name (every one present); the model of a sampled
    component (`sampled`: its outputs change at its steps only) has `outputs`, its
    outputs before the first step, and `step(t, dt, inputs)`, the outputs of the step
    from t [s] over dt [s] for the input vector in spec order."""
    name: str
    description: str
    step: float                          # the communication step it is made for [s]
    records: tuple[type, ...]
    variables: tuple[Variable, ...]
    build: Callable[[dict[str, Any]], Any]
    sampled: bool = False
    outputs_at_end: bool = False         # a sampled step's outputs: the state at its end, not held over it

    def of(self, causality: str) -> tuple[Variable, ...]:
        """The variables of `causality`, in order."""
        return tuple(v for v in self.variables if v.causality == causality)

    def names(self, causality: str) -> tuple[str, ...]:
        """The names of the variables of `causality`, in order."""
        return tuple(v.name for v in self.of(causality))

    def starts(self) -> dict[str, Any]:
        """Every parameter's and input's start value by name."""
        return {v.name: v.start for v in self.variables if v.causality != "output"}

    def refusal(self, values: dict[str, Any]) -> str | None:
        """Why the FMU refuses `values` (parameters and inputs by name) at initialisation,
        None if it takes them: a value outside its variable's range, then a rule of a
        record across its parameters (the record's own ValueError)."""
        for var in self.variables:
            ranged = var.min is not None or var.max is not None
            if var.causality != "output" and ranged and var.name in values:
                problem = var.refusal(values[var.name])
                if problem:
                    return problem
        try:
            for cls in self.records:
                record(cls, values)
        except ValueError as error:
            return str(error)
        return None


def record(cls: type, values: dict[str, Any]) -> Any:
    """The parameter record of type `cls` from the values by name (its defaults for the
    names missing)."""
    return unflatten(cls, values)


def record_variables(*classes: type) -> list[Variable]:
    """The parameters of the records `classes`, with their units, ranges and descriptions."""
    return [Variable(name, "parameter", "Real", meta["unit"], float(value), meta["doc"], meta["lo"], meta["hi"],
                     meta["lo_open"], meta["hi_open"]) for cls in classes for name, value, meta in flatten(cls())]


def _real(causality: str, rows) -> list[Variable]:
    """Real variables of `causality` from (name, start, description, unit) rows."""
    return [Variable(name, causality, "Real", unit, None if causality == "output" else float(start), description)
            for name, start, description, unit in rows]


def _out(rows) -> list[Variable]:
    """Real outputs from (name, description, unit) rows."""
    return _real("output", [(name, None, description, unit) for name, description, unit in rows])


# SNAME names (paper Table I): (name, description, unit)
FORCES = [("X", "surge force", "N"), ("Y", "sway force", "N"), ("Z", "heave force", "N"),
          ("K", "roll moment", "N m"), ("M", "pitch moment", "N m"), ("N", "yaw moment", "N m")]
ETA = [("x", "north position", "m"), ("y", "east position", "m"), ("z", "depth (down)", "m"),
       ("phi", "roll angle", "rad"), ("theta", "pitch angle", "rad"), ("psi", "yaw angle, (-pi, pi]", "rad")]
NU = [("u", "surge velocity", "m/s"), ("v", "sway velocity", "m/s"), ("w", "heave velocity", "m/s"),
      ("p", "roll rate", "rad/s"), ("q", "pitch rate", "rad/s"), ("r", "yaw rate", "rad/s")]
PLANAR = " (the tail moves in the plane of the hull's axis: Z is zero, K and M are the moments of X and Y there)"
JOINTS = len(Fish().link_lengths)
PECTORAL_SIDES = ("port", "starboard")
# The bent tail's added mass beyond the straight tail's (propulsor.tail_water_into): the
# entries of a symmetric matrix over [u, v, r] that the body adds to its mass matrix.
TAIL_MASS = [("Xu", "kg"), ("Xv", "kg"), ("Xr", "kg m"), ("Yv", "kg"), ("Yr", "kg m"), ("Nr", "kg m2")]


def substep_parameter(start: float, what: str) -> Variable:
    """max_substep: the longest RK4 sub-step [s] inside a communication step, > 0 s."""
    return Variable("max_substep", "parameter", "Real", "s", start, f"longest RK4 sub-step {what}", 0.0, None, True)


# The commands' ranges: a pectoral fin's incidence stops at 90 deg (its servo clips at its
# own limit, Servo.pectoral_servo_max_angle); the tail-beat frequency at 10 Hz, above the
# servos' bandwidth (Servo.servo_natural_frequency, 8 Hz): a faster command the tail
# cannot follow (robot fish beat at 0.5-3 Hz, the paper's at 1-2 Hz).
def _command(name: str, start: float, description: str) -> Variable:
    unit, low, high, high_open = {"frequency": ("Hz", 0.0, 10.0, False),
                                  "undulation_angle": ("rad", 0.0, math.pi / 2, True),
                                  "bias": ("rad", None, None, False)}.get(name, ("rad", -math.pi / 2, math.pi / 2,
                                                                                  False))
    return Variable(name, "input", "Real", unit, start, description, low, high, False, high_open)


# --- FishBody -------------------------------------------------------------------------
@dataclass
class Body:
    """FishBody's model: the body physics and its 13 states (position, quaternion, nu)."""
    model: Any
    state: np.ndarray


def build_body(values: dict[str, Any]) -> Body:
    """FishBody's model from its parameters' values (records Fish, Water, InitialState)."""
    start = np.array(dataclasses.astuple(record(InitialState, values)))
    return Body(body_model(record(Fish, values), record(Water, values)), initial_state(start[:6], start[6:]))


def body_outputs(x: np.ndarray, current_ned: np.ndarray) -> list[float]:
    """FishBody's outputs of body state x in a current [SI]."""
    return body_output_values(x, current_ned).tolist()


BODY = Component(
    "FishBody",
    "RoboFish body: 6-DOF Fossen model (M_RB + M_A, C_RB + C_A, quadratic drag, restoring forces, current), "
    "quaternion attitude, RK4",
    0.01, (Fish, Water, InitialState),
    tuple(record_variables(Fish, Water, InitialState)
          + [substep_parameter(0.005, "inside a communication step")]
          + _real("input", [(f"prop_{n}", 0.0, f"{d} from the propulsion", u) for n, d, u in FORCES]
                  + [(f"ctrl_{n}", 0.0, f"{d} from the controller", u) for n, d, u in FORCES]
                  + [(f"current_{c}", 0.0, f"current velocity, {c}", "m/s") for c in ("north", "east", "down")]
                  + [(f"tail_mass_{n}", 0.0, f"the bent tail's extra added mass, {n} entry, from the propulsion "
                      "(symmetric over u, v, r)", u) for n, u in TAIL_MASS])
          + _out([(n, d, u) for n, d, u in ETA + NU]
                 + [(f"{n}_r", f"{d} relative to the water", u) for n, d, u in NU]
                 + [("speed", "speed over ground", "m/s")])),
    build_body)


# --- FishPropulsion -------------------------------------------------------------------
def build_propulsion(values: dict[str, Any]) -> Propulsor:
    """FishPropulsion's model from its parameters' values (Fish, Water, Servo, Gait, Thrust)."""
    return propulsor(record(Fish, values), record(Water, values), record(Servo, values), record(Gait, values),
                     record(Thrust, values))


def propulsion_outputs(model: Propulsor, z: np.ndarray, nu_r: np.ndarray, frequency: float) -> list[float]:
    """FishPropulsion's outputs of state z for the body velocity relative to the water at
    the tail-beat frequency [Hz], at an instant (the step means are the instantaneous
    trailing-edge force with the pectoral fins' load, and the tail's added mass in state z)."""
    tail_mass, fins, force = model.water(z)[0], model.pectoral_load(z, nu_r), model.tail_state(z, nu_r).force
    total = np.where(fins != 0.0, force + fins, force)      # fins at zero leave the tail's force bit for bit
    return propulsion_output_values(z, nu_r, total, frequency, tail_mass, fins, model.constants).tolist()


PROPULSION = Component(
    "FishPropulsion",
    "RoboFish propulsion: servo-driven 4-link tail with caudal fin, Lighthill (1971) elongated-body reactive force "
    "and yaw moment",
    0.01, (Fish, Water, Servo, Gait, Thrust),
    tuple(record_variables(Fish, Water, Servo, Gait, Thrust)
          + [substep_parameter(0.002, "of the servo dynamics")]
          + [_command("frequency", 1.0, "tail-beat frequency"),
             _command("undulation_angle", math.radians(42.0),
                      "undulation angle: the angle the trailing edge sweeps, seen from the first tail joint, from one "
                      "extreme to the other"),
             _command("bias", 0.0, "tail centre-line bias, positive turns to starboard")]
          + [_command(f"pectoral_{side}", 0.0, f"commanded incidence of the {side} pectoral fin, positive leading edge "
                      "up (both positive: the fish rises and pitches up; port above starboard: it rolls to starboard)")
             for side in PECTORAL_SIDES]
          + _real("input", [(f"{n}_r", 0.0, f"body {d} relative to the water", u) for n, d, u in NU])
          + _out([(n, f"{d} of the trailing edge on the body at this instant (the step means *_step hold the water "
                   f"momentum's too){PLANAR if n in 'ZKM' else ''}", u) for n, d, u in FORCES]
                 + [(f"theta_{j}", f"tail joint {j} angle, positive about body z", "rad") for j in range(1, JOINTS + 1)]
                 + [("tip_x", "trailing edge x in the body frame", "m"),
                    ("tip_y", "trailing edge y in the body frame", "m"),
                    ("tip_vx", "trailing edge x velocity relative to the body", "m/s"),
                    ("tip_vy", "trailing edge y velocity relative to the body", "m/s"),
                    ("fin_angle", "caudal fin angle to the body centre line", "rad"),
                    ("gait_phase", "gait phase, wrapped to [0, 2 pi)", "rad")]
                 + [(f"{n}_step", f"{d} on the body, mean over the last communication step", u) for n, d, u in FORCES]
                 + [("fin_angle_of_attack", "angle of attack of the caudal fin: its trailing edge's motion through the "
                     "water to its chord", "rad"),
                    ("fin_pitch_lead", "phase by which the fin angle leads the lateral position of its pivot, the last "
                     "joint, (-pi, pi]; about 90 deg for a feathering fin", "rad"),
                    ("tip_amplitude", "amplitude of the trailing edge's lateral motion (half its peak-to-peak)", "m")]
                 + [(f"tail_mass_{n}", f"the bent tail's added mass beyond the straight tail's, {n} entry, mean over "
                     "the last communication step", u) for n, u in TAIL_MASS]
                 + [(f"pectoral_{side}_angle", f"incidence of the {side} pectoral fin, positive leading edge up", "rad")
                    for side in PECTORAL_SIDES]
                 + [(f"pectoral_{n}", f"{d} of the pectoral fins' incidences on the body, mean over the last "
                     f"communication step (part of {n}_step)", u) for n, d, u in FORCES])),
    build_propulsion)


# --- FishController -------------------------------------------------------------------
def build_controller(values: dict[str, Any]) -> Controller:
    """FishController's law from its parameters' and inputs' values, its `outputs` those
    before the first sample (robofish.controller.initial_outputs)."""
    law = Controller(int(values["mode"]), record(ControllerSettings, values),
                     body_model(record(Fish, values), record(Water, values)), parse_waypoints(values["waypoints"]),
                     int(values["depth_mode"]), int(values["roll_hold"]))
    law.outputs_before = initial_outputs(values["frequency"], values["undulation_angle"], values["psi"],
                                         law.waypoints, [values[f"pectoral_{side}"] for side in PECTORAL_SIDES])
    return law


def _integer(name: str, start: int, low: int, high: int, description: str) -> Variable:
    return Variable(name, "parameter", "Integer", "1", start, description, low, high)


CONTROLLER = Component(
    "FishController",
    "RoboFish controller: open loop, turn, zig-zag, heading hold, 6-DOF PID tracking of eta, ILOS waypoint "
    "following with the tail; pitch, depth and roll autopilots by the pectoral fins",
    0.02, (ControllerSettings, Fish, Water),
    tuple([_integer("mode", 0, int(min(MODES)), int(max(MODES)),
                    "control mode: 0 open loop, 1 turn, 2 zig-zag, 3 heading hold, 4 track, 5 path"),
           _integer("depth_mode", 0, min(DEPTH_MODES), max(DEPTH_MODES),
                    "pectoral fins: 0 incidences from the inputs pectoral_port and pectoral_starboard, 1 pitch hold to "
                    "theta_ref, 2 depth to z_ref (mode 5: to the path's depth)"),
           _integer("roll_hold", 0, 0, 1, "pectoral fins: 1 holds phi_ref by their differential incidence, 0 off"),
           Variable("waypoints", "parameter", "String", None, "",
                    "the path of mode 5: waypoints separated by ';', each 'north,east,depth,speed' in m, m, m and m/s, "
                    "depth and speed optional (a depth is followed with depth_mode 2; left out: the one before's)")]
          + record_variables(ControllerSettings, Fish, Water)
          + _real("input", [(n, 0.0, f"measured {d}", u) for n, d, u in ETA + NU])
          + [_command("frequency", 1.0, "commanded tail-beat frequency (passed through)"),
             _command("undulation_angle", math.radians(42.0), "commanded undulation angle (passed through)"),
             _command("bias", 0.0, "commanded bias in open loop (passed through)")]
          + [_command(f"pectoral_{side}", 0.0, f"commanded incidence of the {side} pectoral fin with depth_mode 0 "
                      "(passed through; its share with roll_hold 1)") for side in PECTORAL_SIDES]
          + _real("input", [(f"{n}_ref", 1.0 if n == "z" else 0.0, f"reference {d} for tracking and heading hold", u)
                            for n, d, u in ETA])
          + _out([("tail_frequency", "tail-beat frequency to the propulsion", "Hz"),
                  ("tail_undulation_angle", "undulation angle to the propulsion", "rad"),
                  ("tail_bias", "tail bias to the propulsion", "rad")]
                 + [(f"pectoral_{side}_incidence", f"incidence of the {side} pectoral fin to the propulsion", "rad")
                    for side in PECTORAL_SIDES]
                 + [(n, f"controller {d} on the body", u) for n, d, u in FORCES]
                 + [(f"e_{n}", f"tracking error of {d}, reference - measured", u) for n, d, u in ETA]
                 + [("heading", "yaw averaged over one tail-beat period, unwrapped", "rad"),
                    ("path_cross_track", "path: error to the path, positive to starboard: the cross-track error to the "
                     "leg steered along, or to the leg before while that is nearer, after the wheel-over line", "m"),
                    ("path_target", "path: number of the waypoint steered to, 1 first, waypoints + 1 when done (0: not "
                     "in path mode)", "1"),
                    ("path_reached", "path: waypoints reached so far: the last within the acceptance radius, an inner "
                     "one with the cross-track error within it at its wheel-over line", "1"),
                    ("path_waypoints", "path: number of waypoints of the path", "1"),
                    ("pitch_desired", "fins: the pitch the depth loop steers to (depth_mode 1 and 2)", "rad"),
                    ("path_depth_error", "path: the path's depth abreast of the fish less its depth, positive when the "
                     "fish is above the path", "m"),
                    ("path_unreachable", "path: waypoints given up so far as unreachable: inside the fish's turning "
                     "circle toward them as they became the target", "1")])),
    build_controller, sampled=True)
assert len(CONTROLLER.of("output")) == CONTROLLER_OUTPUT_SIZE, "controller.control_step writes these outputs"


# --- FishCurrent ----------------------------------------------------------------------
def current_outputs(settings: Current, speed_now: float) -> list[float]:
    """FishCurrent's outputs for the current's instantaneous speed [m/s]."""
    velocity = current_velocity(speed_now, settings.current_direction, settings.current_vertical_angle)
    return [*map(float, velocity), speed_now]


class CurrentSpeed:
    """FishCurrent's model: the current's speed, constant or with a first-order Gauss-Markov
    deviation drawn from `rng` (seeded with gm_seed)."""

    def __init__(self, settings: Current, seed: int) -> None:
        self.settings, self.rng, self.deviation = settings, np.random.default_rng(seed), 0.0
        self.outputs_before = current_outputs(settings, settings.current_speed)

    def step(self, t: float, dt: float, inputs: np.ndarray) -> list[float]:
        """The outputs dt [s] on (the deviation advanced when it varies)."""
        s = self.settings
        if s.gm_sigma > 0.0:
            self.deviation = gauss_markov_step(self.deviation, dt, s.gm_time_constant, s.gm_sigma,
                                               self.rng.standard_normal())
        return current_outputs(s, max(0.0, s.current_speed + self.deviation))


CURRENT = Component(
    "FishCurrent", "RoboFish ocean current: constant, irrotational, optional Gauss-Markov speed (Fossen 2011 ch. 8)",
    0.1, (Current,),
    tuple(record_variables(Current)
          + _out([("current_north", "current velocity, north", "m/s"), ("current_east", "current velocity, east", "m/s"),
                  ("current_down", "current velocity, down", "m/s"),
                  ("current_speed_now", "current speed at this instant", "m/s")])
          + [_integer("gm_seed", 0, 0, 2**31 - 1, "seed of the Gauss-Markov noise")]),
    lambda values: CurrentSpeed(record(Current, values), int(values["gm_seed"])), sampled=True, outputs_at_end=True)

# Communication step each FMU is made for [s] (its DefaultExperiment stepSize, the
# orchestrator's default and the SSP's step-size hint): the current changes over
# minutes, the controller samples at 50 Hz, tail and body exchange forces at 100 Hz.
COMPONENTS = {c.name: c for c in (CURRENT, CONTROLLER, PROPULSION, BODY)}
COMMUNICATION_STEPS = {name: c.step for name, c in COMPONENTS.items()}


def fills(record_type: np.dtype, names: tuple[str, ...], prefixes: dict[str, str]) -> bool:
    """True if the variables `names`, in order, fill the fields of `record_type` (float64
    each): a field takes as many as it holds numbers, named `prefixes[field]` + anything,
    or the field's own name for one number."""
    start = 0
    for field in record_type.names:
        count = record_type[field].shape[0] if record_type[field].shape else 1
        taken, start = names[start:start + count], start + count
        if not all(n == field if field not in prefixes else n.startswith(prefixes[field]) for n in taken):
            return False
    return start == len(names) and record_type.itemsize == 8 * len(names)


assert fills(BODY_LOADS, BODY.names("input"), {"propulsion": "prop_", "control": "ctrl_", "current": "current_",
                                               "tail_mass": "tail_mass_"}), "body.advance_body reads them by name"
assert fills(PROPULSION_COMMANDS, PROPULSION.names("input"), {"pectoral": "pectoral_", "nu_r": ""}), \
    "propulsor.advance_propulsion reads them"
assert fills(CONTROLLER_INPUTS_RECORD, CONTROLLER.names("input"), {"eta": "", "nu": "", "pectoral": "pectoral_",
                                                                   "eta_ref": ""}), \
    "controller.Controller.step reads them by name"
