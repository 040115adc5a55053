"""Verification: the co-simulation against the monolithic reference solution and
against a thrust-equals-drag balance computed here, independently of any run."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from orchestrator.master import RunOptions
from orchestrator.monolithic import simulate_monolithic
from orchestrator.rundir import read_results
from orchestrator.scenario import load_scenario
from orchestrator.system import fish_system
from orchestrator.verify import errors, study
from robofish.damping import drag_model
from robofish.integrators import integrate
from robofish.parameters import Fish, Gait, Servo, Thrust, Water
from robofish.propulsor import propulsor

SCENARIOS = "scenarios"


@pytest.fixture(scope="module")
def monolithic():
    cache = {}

    def run(name):
        if name not in cache:
            cache[name] = simulate_monolithic(fish_system(), load_scenario(f"{SCENARIOS}/{name}.csv"))
        return cache[name]
    return run


def test_steady_speed_matches_the_thrust_drag_balance(run_scenario):
    """Cycle-mean Lighthill thrust of the tail on a fish held at speed U equals the hull
    drag at U* (root find); the free-swimming fish, which also recoils, ends near U*."""
    fish, water = Fish(), Water()
    tail, drag = propulsor(fish, water, Servo(), Gait(), Thrust()), drag_model(fish, water)

    def net_force(speed):
        z, h, thrust = tail.initial_state(), 0.002, []
        for k in range(3000):                        # 6 s; the last 3 cycles are averaged
            z = integrate(lambda t, s: tail.derivative(s, 1.0, math.radians(42), 0.0), k * h, z, h, h, tail.project)
            if k >= 1500:
                thrust.append(tail.tail_state(z, np.array([speed, 0, 0, 0, 0, 0])).force[0])
        return np.mean(thrust) + drag.force(np.array([speed, 0, 0, 0, 0, 0]))[0]

    balance = brentq(net_force, 0.2, 0.6, xtol=1e-4)
    _, _, summary = run_scenario("forward")
    assert summary["mean_surge_speed_m_s"] == pytest.approx(balance, rel=0.05)


def test_monolithic_writes_the_same_columns_as_the_co_simulation(run_scenario, monolithic):
    _, out, _ = run_scenario("forward")
    frame, _ = read_results(out)
    reference = monolithic("forward").frame
    assert list(reference.columns) == list(frame.columns)
    assert np.allclose(reference["time"], frame["time"], rtol=0.0, atol=1e-9)


def test_forward_co_simulation_is_within_one_percent_of_the_reference(run_scenario, monolithic):
    _, out, summary = run_scenario("forward")
    frame, _ = read_results(out)
    assert errors(frame, monolithic("forward").frame)["mean_surge_speed_rel"] < 0.01


def test_zigzag_co_simulation_yaw_is_within_half_a_degree_of_the_reference(run_scenario, monolithic):
    _, out, _ = run_scenario("zigzag")
    frame, _ = read_results(out)
    assert errors(frame, monolithic("zigzag").frame)["yaw_max_deg"] < 0.5


@pytest.mark.parametrize("coupling, order", [("gauss-seidel", 2.0), ("jacobi", 1.0)])
def test_coupling_error_shrinks_at_its_order_as_the_steps_shrink(fmu_dir, coupling, order):
    """Gauss-Seidel with the step-mean tail force and extrapolated body velocity is second
    order; Jacobi delays the controller's commands by a step and stays first order."""
    scenario = load_scenario(f"{SCENARIOS}/forward.csv")
    table = study(fish_system(), scenario, fmu_dir, RunOptions(stop_time=8.0), factors=(1, 2),
                  couplings=(coupling,), log=lambda line: None)
    coarse, fine = table.iloc[0], table.iloc[1]
    assert fine["position_max_m"] < coarse["position_max_m"]
    assert abs(fine["order_position"] - order) < 0.35
