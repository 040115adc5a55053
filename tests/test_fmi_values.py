"""The Real values an FMU shares with its guard (fmu_src/robofish_reals.py): fmi2SetReal of
inputs and fmi2GetReal served in C without a Python call, everything else the Python way
with the same statuses and messages, and the sharing renewed by fmi2Reset."""
from __future__ import annotations

import math
import sys
from contextlib import contextmanager

import pytest

from fmi_host import ERROR, OK, Host

PYTHON_ACCESS = {"set_real", "get_real"}       # robofish_fmi.FishFmu's Python way


@contextmanager
def python_calls():
    """A list that collects the names of the FMU's Python accessors called meanwhile."""
    called: list[str] = []

    def profile(frame, event, arg):
        if event == "call" and frame.f_code.co_name in PYTHON_ACCESS and "robofish_fmi" in frame.f_code.co_filename:
            called.append(frame.f_code.co_name)
    sys.setprofile(profile)
    try:
        yield called
    finally:
        sys.setprofile(None)


@pytest.fixture
def body(fmu_dir):
    host = Host(fmu_dir, "FishBody")
    yield host
    host.free()


def inputs_and_outputs(host: Host) -> tuple[list[int], list[int]]:
    variables = host.md.modelVariables
    return ([v.valueReference for v in variables if v.causality == "input"],
            [v.valueReference for v in variables if v.causality == "output"])


def test_a_step_sets_and_gets_its_reals_without_entering_python(body):
    ins, outs = inputs_and_outputs(body)
    assert body.initialise() == OK
    with python_calls() as called:
        body.slave.setReal(ins, [0.5] * len(ins))
        got_inputs = body.slave.getReal(ins)
        body.slave.doStep(0.0, 0.01)
        got_outputs = body.slave.getReal(outs)
        parameter = body.slave.getReal([body.vr["density"]])
    assert called == []
    assert got_inputs == [0.5] * len(ins)
    assert all(math.isfinite(v) for v in got_outputs) and parameter[0] > 0


def test_the_guard_serves_a_parameter_before_initialisation(body):
    with python_calls() as called:
        body.slave.setupExperiment(startTime=0.0)
        body.slave.enterInitializationMode()
        body.slave.setReal([body.vr["density"]], [-5.0])
    assert called == []
    assert body.status("exitInitializationMode") == ERROR            # the model saw the value
    assert "parameter density must be > 0 kg/m3, got -5.0" in body.last()[2]


@pytest.mark.parametrize("name, rule", [("u", "is an output and cannot be set"),
                                        ("density", "is fixed: set it before fmi2ExitInitializationMode")])
def test_what_the_guard_does_not_serve_goes_the_python_way(body, name, rule):
    assert body.initialise() == OK
    with python_calls() as called:
        status = body.status("setReal", [body.vr[name]], [1.0])
    assert called == ["set_real"]
    assert status == ERROR and rule in body.last()[2]


def test_an_unknown_value_reference_goes_the_python_way(body):
    assert body.initialise() == OK
    with python_calls() as called:
        status = body.status("getReal", [10_000])
    assert called == ["get_real"] and status == ERROR
    assert "no variable has value reference 10000" in body.last()[2]


def test_after_a_reset_the_new_python_object_shares_its_values(fmu_dir):
    """pythonfmu's fmi2Reset makes a new Python object: the guard must take its arrays and
    forget the old ones (a step after it matches a fresh instance's, value for value)."""
    def run(host: Host, reset_first: bool) -> list[float]:
        ins, outs = inputs_and_outputs(host)
        if reset_first:
            assert host.initialise() == OK
            host.slave.setReal(ins, [0.3] * len(ins))
            host.slave.doStep(0.0, 0.01)
            assert host.status("reset") == OK
        assert host.initialise() == OK
        with python_calls() as called:
            host.slave.setReal(ins, [0.1 * (i % 7) for i in range(len(ins))])
            host.slave.doStep(0.0, 0.01)
            values = host.slave.getReal(outs)
        assert called == []
        return values
    fresh, reset = Host(fmu_dir, "FishBody"), Host(fmu_dir, "FishBody")
    try:
        assert run(reset, True) == run(fresh, False)
    finally:
        fresh.free()
        reset.free()


def test_an_input_check_by_closed_range_refuses_exactly_what_the_rule_refuses():
    """FishFmu.check_inputs compares with Variable.closed_range instead of building the
    refusal's text: on and beside every bound of every ranged input and parameter, and
    for NaN and the infinities, the two agree."""
    from robofish_interface import COMPONENTS
    ranged = [v for c in COMPONENTS.values() for v in c.variables
              if v.type == "Real" and (v.min is not None or v.max is not None)]
    assert any(v.min_open or v.max_open for v in ranged) and any(v.causality == "input" for v in ranged)
    for var in ranged:
        lo, hi = var.closed_range()
        probes = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308]
        for bound in (var.min, var.max):
            if bound is not None:
                b = float(bound)
                probes += [b, math.nextafter(b, math.inf), math.nextafter(b, -math.inf), b + 1.0, b - 1.0]
        for value in probes:
            assert (lo <= value <= hi) == (var.refusal(value) is None), (var.name, value)
