"""Monolithic reference solution: the same scenario as one coupled ODE, no FMU involved.

The body (13 states) and the propulsion (1 + 2N states) are one ODE, the tail force
computed from the states at every evaluation (no coupling delay, no zero-order hold),
integrated by scipy's `solve_ivp` (DOP853, rtol 1e-9, atol 1e-10) between sample
instants. The controller is the same sampled law as in the co-simulation
(robofish.controller.Controller at the controller's step, commands held between
samples), and the current the same process at the current's step (the value of a
step held over it). Physics, controller logic and output columns are those of the
FMUs (robofish and robofish.interface): nothing is written twice.

Differences from a co-simulation are therefore coupling errors only, with one
exception by design: under Gauss-Seidel a slow current FMU computes ahead (its value
for t + h is seen from t), while here the value of [t, t + h) is the one at t; with a
constant current the two agree.
"""
from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
from scipy.integrate import solve_ivp

from robofish import interface
from robofish.body import body_model, initial_state, mass_inverse, normalize, relative_velocity
from robofish.controller import Controller, ControllerSettings, initial_outputs, parse_waypoints
from robofish.current import gauss_markov_step
from robofish.parameters import Current, Fish, Gait, InitialState, Servo, Thrust, Water, flatten, unflatten
from robofish.propulsor import propulsor, turning_force

from ..errors import RunError, UserError
from ..hosts.fmu_builder import parameter_ranges
from ..scenario.files import Scenario
from .plan import RunOptions, Schedule, driven_series, resolve_parameters, timeline
from .run_result import RunResult, flat_parameters, result_columns
from .system import System

RTOL, ATOL = 1e-9, 1e-10
UNIT = re.compile(r"\[([^\[\]]+)\]\s*$")

INPUTS = {"FishBody": interface.BODY_INPUTS, "FishPropulsion": interface.PROPULSION_INPUTS,
          "FishController": interface.CONTROLLER_INPUTS, "FishCurrent": []}
OUTPUTS = {"FishBody": interface.BODY_OUTPUTS, "FishPropulsion": interface.PROPULSION_OUTPUTS,
           "FishController": interface.CONTROLLER_OUTPUTS, "FishCurrent": interface.CURRENT_OUTPUTS}
INTEGERS = {"FishController": [("mode", 0, interface.MODE_DESCRIPTION)],
            "FishCurrent": [("gm_seed", 0, interface.SEED_DESCRIPTION)]}
STRINGS = {"FishController": [("waypoints", "", interface.WAYPOINTS_DESCRIPTION)]}


@dataclass(frozen=True)
class Variable:
    """What the master needs to know of a variable, as a model description would say it."""
    name: str
    causality: str
    type: str
    unit: str | None
    start: float | str | None
    valueReference: int = 0
    min: float | None = None
    max: float | None = None


def _unit(description: str) -> str | None:
    match = UNIT.search(description)
    return match.group(1).strip() if match else None


def interface_variables(kind: str) -> dict[str, Variable]:
    """The variables of component `kind`, from robofish.interface, with the ranges its
    FMU's model description has (as its FMU declares them)."""
    rows = []
    for cls in interface.RECORDS[kind]:
        rows += [Variable(n, "parameter", "Real", m["unit"], v) for n, v, m in flatten(cls())]
    rows += [Variable(n, "parameter", "Real", _unit(d), s) for n, s, d in interface.EXTRA_PARAMETERS[kind]]
    rows += [Variable(n, "parameter", "Integer", "1", s) for n, s, d in INTEGERS.get(kind, [])]
    rows += [Variable(n, "parameter", "String", None, s) for n, s, d in STRINGS.get(kind, [])]
    rows += [Variable(n, "input", "Real", _unit(d), s) for n, s, d in INPUTS[kind]]
    rows += [Variable(n, "output", "Real", _unit(d), None) for n, d in OUTPUTS[kind]]
    ranges = parameter_ranges(kind)
    return {v.name: replace(v, min=ranges.get(v.name, (None, None))[0], max=ranges.get(v.name, (None, None))[1])
            for v in rows}


def resolve_without_fmus(system: System, parameters: dict) -> tuple[dict, dict[str, dict[str, float]]]:
    """(instances with their interface variables, instance -> {variable: SI value}): the
    master's parameter resolution and range checks, with robofish.interface for the
    FMUs, then the rules the FMUs check at initialisation (`check_records`)."""
    instances = {name: SimpleNamespace(name=name, variables=interface_variables(kind))
                 for name, kind in system.kinds().items()}
    values, origins = resolve_parameters(instances, parameters, system.driven_inputs())
    check_records(system.kinds(), values, origins)
    return instances, values


NAMED = re.compile(r"parameter (\w+)")


def check_records(kinds: dict[str, str], values: dict[str, dict[str, float]],
                  origins: dict[str, dict[str, str]]) -> None:
    """UserError for the first parameter any instance's records refuse (an open bound, a
    rule across parameters), as the FMU would at initialisation, led by its origin."""
    for inst, kind in kinds.items():
        given, where = values.get(inst, {}), origins.get(inst, {})

        def fail(name: str, message: str) -> None:
            raise UserError(f"{where.get(name, 'default')}: {inst}.{message}")

        for cls in interface.RECORDS.get(kind, ()):
            fields = {n: given.get(n, v) for n, v, _ in flatten(cls())}
            try:
                unflatten(cls, fields)
            except ValueError as error:
                named = NAMED.search(str(error))
                fail(named.group(1) if named else next(iter(fields)), str(error).replace("parameter ", "", 1))
        for name, _, _ in interface.EXTRA_PARAMETERS.get(kind, []):
            if name in given and not given[name] > 0.0:
                fail(name, f"{name} must be > 0 s, got {given[name]:g}")


def simulate_monolithic(system: System, scenario: Scenario, options: RunOptions | None = None) -> RunResult:
    """Run `scenario` as one ODE; same result columns and RunResult as `master.simulate`."""
    options = options or RunOptions()
    if scenario.fmus:
        raise UserError(f"{next(iter(scenario.fmus.values()))[1]}: the monolithic reference runs the project's own "
                        "models; a scenario that swaps an FMU in runs as a co-simulation only")
    grid = timeline(system, scenario, options)
    stop_time, steps, base, n_ticks, out_ratio = grid.stop_time, grid.steps, grid.base, grid.n_ticks, grid.out_ratio
    by_kind = {kind: name for name, kind in system.kinds().items()}
    instances, values = resolve_without_fmus(system, {**scenario.parameters, **options.parameters})

    def params(kind: str) -> dict[str, float]:
        inst = instances[by_kind[kind]]
        out = {n: v.start for n, v in inst.variables.items() if v.causality in ("parameter", "input")}
        return {**out, **values[inst.name]}

    try:
        p_body, p_prop, p_ctrl, p_cur = (params(k) for k in ("FishBody", "FishPropulsion", "FishController",
                                                              "FishCurrent"))
        body = body_model(unflatten(Fish, p_body), unflatten(Water, p_body))
        prop = propulsor(unflatten(Fish, p_prop), unflatten(Water, p_prop), unflatten(Servo, p_prop),
                         unflatten(Gait, p_prop), unflatten(Thrust, p_prop))
        law = Controller(int(p_ctrl["mode"]), unflatten(ControllerSettings, p_ctrl),
                         body_model(unflatten(Fish, p_ctrl), unflatten(Water, p_ctrl)),
                         parse_waypoints(p_ctrl["waypoints"]))
        current = unflatten(Current, p_cur)
        init = unflatten(InitialState, p_body)
    except ValueError as error:
        raise RunError(f"monolithic: {error}") from None

    ctrl_name, cur_name = by_kind["FishController"], by_kind["FishCurrent"]
    r_ctrl, r_cur = (int(round(steps[n] / base)) for n in (ctrl_name, cur_name))
    ctrl_vars = instances[ctrl_name].variables
    n_samples = math.ceil(n_ticks / r_ctrl)
    schedules = {}
    for series in driven_series(scenario, options):
        inst_name, _, var_name = series.target.partition(".")
        if inst_name != ctrl_name:
            raise UserError(f"{series.origin}: the monolithic model takes time series on {ctrl_name} inputs only, "
                            f"not {series.target}")
        var = ctrl_vars.get(var_name)
        if var is None or var.causality != "input":
            raise UserError(f"{series.origin}: {series.target} is not an input of {ctrl_name}")
        schedules[var_name] = Schedule([(series, var)], steps[ctrl_name], n_samples)

    def command(name: str, j: int) -> float:
        return float(schedules[name][j][0]) if name in schedules else float(p_ctrl[name])

    rng = np.random.default_rng(int(p_cur["gm_seed"]))
    deviation, speed_now = 0.0, current.current_speed
    state = np.concatenate((initial_state(np.array(
        [init.x_0, init.y_0, init.z_0, init.phi_0, init.theta_0, init.psi_0]),
        np.array([init.u_0, init.v_0, init.w_0, init.p_0, init.q_0, init.r_0])), prop.initial_state()))
    columns = [f"{c.name}.{n}" for c in system.components for n, _ in OUTPUTS[c.fmu]]
    units = {"time": "s", **{f"{c.name}.{n}": _unit(d) or "1" for c in system.components
                             for n, d in OUTPUTS[c.fmu]}}
    cur_out = interface.current_outputs(current, speed_now)
    ctrl_out = initial_outputs(p_ctrl["frequency"], p_ctrl["undulation_angle"], init.psi_0, law.waypoints)
    commands = (p_ctrl["frequency"], p_ctrl["undulation_angle"], p_ctrl["bias"], np.zeros(6))

    def row(y: np.ndarray) -> list[float]:
        vc = np.array(cur_out[:3])
        nu_r = relative_velocity(y[:13], vc)
        outputs = {cur_name: cur_out, ctrl_name: ctrl_out,
                   by_kind["FishPropulsion"]: interface.propulsion_outputs(prop, y[13:], nu_r, commands[0]),
                   by_kind["FishBody"]: interface.body_outputs(y[:13], vc)}
        return [v for c in system.components for v in outputs[c.name]]

    planar = [0, 1, 5]               # the tail's water momentum has X, Y and N components

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        vc = np.array(cur_out[:3])
        xb, zp = y[:13], y[13:]
        frequency, angle, bias, tau_ctrl = commands
        nu_r = relative_velocity(xb, vc)
        tail_rate = prop.derivative(zp, frequency, angle, bias)
        # the tail's water momentum Q = G nu + q (propulsor.py): -(dQ/dz z_dot) and the turning
        # terms as forces, G in the mass matrix
        g, q = prop.water(zp)
        eps = 1e-6
        shape_rate = (prop.momentum(zp + eps * tail_rate, nu_r) - prop.momentum(zp - eps * tail_rate, nu_r)) / (2 * eps)
        tau = prop.tail_state(zp, nu_r).force + tau_ctrl
        tau[planar] += np.array(turning_force(g, q, nu_r)) - shape_rate
        body_rate = body.derivative(xb, tau, vc)
        body_rate[7:] = mass_inverse(body.constants, g).reshape(6, 6) @ (body.m_matrix @ body_rate[7:])
        return np.concatenate((body_rate, tail_rate))

    events = sorted({k for k in range(0, n_ticks, r_ctrl)} | {k for k in range(0, n_ticks, r_cur)} | {n_ticks})
    rows, times = [row(state)], [0]
    start, status, error = time.perf_counter(), "ok", None
    try:
        for k_a, k_b in zip(events[:-1], events[1:]):
            if k_a % r_cur == 0 and k_a > 0 and current.gm_sigma > 0.0:
                deviation = gauss_markov_step(deviation, steps[cur_name], current.gm_time_constant,
                                              current.gm_sigma, rng.standard_normal())
                speed_now = max(0.0, current.current_speed + deviation)
                cur_out = interface.current_outputs(current, speed_now)
            if k_a % r_ctrl == 0:
                j = k_a // r_ctrl
                eta, nu = interface.body_outputs(state[:13], np.array(cur_out[:3]))[:6], state[7:13]
                out = law.step(k_a * base, steps[ctrl_name], np.concatenate((
                    eta, nu, [command(n, j) for n in ("frequency", "undulation_angle", "bias")],
                    [command(f"{n}_ref", j) for n, _, _ in interface.ETA])))
                ctrl_out = out.tolist()
                commands = (float(out[0]), float(out[1]), float(out[2]), out[3:9].copy())
            marks = [k for k in range(k_a + 1, k_b) if k % out_ratio == 0]
            solution = solve_ivp(rhs, (k_a * base, k_b * base), state, method="DOP853", rtol=RTOL, atol=ATOL,
                                 t_eval=[k * base for k in marks] + [k_b * base])   # the end is always the last
            if not solution.success or not np.isfinite(solution.y).all():
                raise RunError(f"monolithic: integration failed at t = {k_a * base:g} s: {solution.message}")
            if k_b % out_ratio == 0 or k_b == n_ticks:
                marks.append(k_b)
            for k, y in zip(marks, solution.y.T):
                rows.append(row(y))
                times.append(k)
            state = np.concatenate((normalize(solution.y[:13, -1]), prop.project(solution.y[13:, -1])))
    except RunError as failure:
        status, error = "failed", str(failure)
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted by the user (Ctrl-C)"
    data = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return RunResult(columns=result_columns(np.array(times) * base, data, columns), units=units, status=status,
                     error=error, steps=steps, base_step=base,
                     coupling="monolithic", stop_time=stop_time, load_time_s=0.0,
                     simulation_time_s=time.perf_counter() - start, do_steps=0, parameters=flat_parameters(values))
