"""The FMI 2.0 contract on the paths a host can take beyond the happy one, through
fmpy's FMU2Slave: the status each call returns, the message logged with it, and the
instance's state afterwards (the FMI guard, fmu_src/guard/fmi2_guard.c, and
robofish_fmi's error handling). One test per row of the table "Statuses a host can
rely on" in docs/fmus.md."""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import pytest

from fmi_host import DISCARD, ERROR, OK, Host

LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3          # fmi2StatusKind


@pytest.fixture
def host(fmu_dir):
    made = []

    def make(kind="FishBody", **kwargs) -> Host:
        made.append(Host(fmu_dir, kind, **kwargs))
        return made[-1]
    yield make
    for h in made:
        h.free()


@pytest.mark.parametrize("value", [-5.0, math.nan, math.inf, 0.0])
def test_a_parameter_out_of_range_is_an_error_naming_instance_variable_value_and_rule(host, value):
    body = host()
    assert body.initialise(density=value) == ERROR
    status, category, message = body.last()
    assert (status, category) == (ERROR, "logStatusError")
    rule = "a finite number" if not math.isfinite(value) else "> 0 kg/m3"
    assert message.startswith(f"fishbody: parameter density must be {rule}, got {value!r} at initialisation")
    assert body.status("doStep", 0.0, 0.01) == ERROR               # the instance is in its error state
    assert "not allowed in state error" in body.last()[2]
    assert body.status("reset") == OK and body.initialise() == OK   # reset: usable again
    assert body.status("doStep", 0.0, 0.01) == OK


def test_error_messages_reach_the_host_with_logging_off_and_debug_messages_do_not(host):
    body = host(logging=False)
    assert body.initialise(density=-1.0) == ERROR
    assert [s for s, _, _ in body.log] == [ERROR]


@pytest.mark.slow
def test_a_hundred_instantiate_error_free_cycles_in_one_process(fmu_dir):
    """In a child process, so that a crash is seen as one (it was a segfault on main).
    The child ends as the orchestrator does, without interpreter finalization: the loaded
    pythonfmu libraries' static destructors can abort a process at exit (seen once in CI
    after "done": 'corrupted double-linked list'; process.exit_without_finalizers)."""
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from pathlib import Path
        from fmi_host import Host, ERROR
        from orchestrator.process import exit_without_finalizers
        for i in range(100):
            body = Host(Path({str(fmu_dir)!r}), "FishBody")
            assert body.initialise(density=-5.0) == ERROR, i
            body.free()
        print("done")
        exit_without_finalizers(0)
        """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.strip() == "done", done.stderr[-2000:]


def test_setting_a_fixed_parameter_after_initialisation_or_an_output_is_an_error(host):
    body = host()
    assert body.initialise() == OK
    assert body.status("setReal", [body.vr["density"]], [1000.0]) == ERROR
    assert "parameter density is fixed: set it before fmi2ExitInitializationMode" in body.last()[2]
    other = host()
    assert other.initialise() == OK
    assert other.status("setReal", [other.vr["speed"]], [1.0]) == ERROR
    assert "fishbody: fmi2SetReal to 1.0: variable speed is an output and cannot be set" == other.last()[2]
    inputs = host()
    assert inputs.initialise() == OK
    assert inputs.status("setReal", [inputs.vr["prop_X"]], [0.1]) == OK      # inputs stay settable


def test_a_step_that_is_not_positive_and_finite_is_an_error(host):
    for h in (0.0, -0.01, math.nan, math.inf):
        body = host()
        assert body.initialise() == OK
        assert body.status("doStep", 0.0, h) == ERROR
        assert "the communication step must be a positive finite number" in body.last()[2]


def test_a_wrong_guid_is_refused_at_instantiation(fmu_dir):
    with pytest.raises(Exception, match="Failed to instantiate"):
        Host(fmu_dir, "FishBody", guid="{00000000-0000-0000-0000-000000000000}")


def test_a_step_before_initialisation_and_a_call_of_the_wrong_type_are_errors(host):
    body = host()
    assert body.status("doStep", 0.0, 0.01) == ERROR
    assert "fmi2DoStep is not allowed in state instantiated" in body.last()[2]
    current = host("FishCurrent")
    current.slave.setupExperiment(startTime=0.0)
    current.slave.enterInitializationMode()
    assert current.status("setInteger", [current.vr["current_speed"]], [1]) == ERROR
    assert "variable current_speed is of type Real, not Integer" in current.last()[2]
    reader = host("FishCurrent")
    reader.slave.setupExperiment(startTime=0.0)
    reader.slave.enterInitializationMode()
    assert reader.status("getReal", [reader.vr["gm_seed"]]) == ERROR
    assert reader.status("getInteger", [999]) == ERROR


def test_the_status_returned_is_the_status_logged(host):
    """A user error: logged as error, returns fmi2Error; a step that blows up: logged as
    discard, returns fmi2Discard (the host may retry a smaller step)."""
    body = host()
    assert body.initialise(u_0=1e100) == OK
    assert body.status("doStep", 0.0, 0.01) == DISCARD
    assert body.last()[:2] == (DISCARD, "logStatusDiscard")
    propulsion = host("FishPropulsion")
    assert propulsion.initialise() == OK
    propulsion.slave.setReal([propulsion.vr["frequency"]], [-1.0])
    assert propulsion.status("doStep", 0.0, 0.01) == ERROR
    assert propulsion.last()[:2] == (ERROR, "logStatusError")
    assert "input frequency must be >= 0 Hz, got -1.0" in propulsion.last()[2]


def test_the_last_successful_time_and_terminated_are_pythonfmus(host):
    """fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated) as
    pythonfmu keeps them, the guard stepping the model itself: NaN before a step, the end of
    the last step taken, its start after a discard, and terminated from a discard on."""
    body = host()
    assert body.initialise() == OK
    assert math.isnan(body.slave.getRealStatus(LAST_SUCCESSFUL_TIME))
    assert body.status("doStep", 0.0, 0.01) == OK and body.status("doStep", 0.01, 0.01) == OK
    assert body.slave.getRealStatus(LAST_SUCCESSFUL_TIME) == 0.02 and not body.slave.getBooleanStatus(TERMINATED)
    blown = host()
    assert blown.initialise(u_0=1e100) == OK
    assert blown.status("doStep", 0.5, 0.01) == DISCARD
    assert blown.slave.getRealStatus(LAST_SUCCESSFUL_TIME) == 0.5 and blown.slave.getBooleanStatus(TERMINATED)


def test_a_bug_in_a_step_is_fatal_naming_the_exception_and_the_instance_is_freed(fmu_dir):
    """An exception the model does not catch (a bug) while the guard steps it: fmi2Fatal,
    logged as fatal with the exception's type and text; fmi2FreeInstance frees it cleanly."""
    code = textwrap.dedent(f"""
        import gc, sys; sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from pathlib import Path
        from pythonfmu import Fmi2Slave
        from fmi_host import Host, ERROR, FATAL
        from orchestrator.process import exit_without_finalizers
        body = Host(Path({str(fmu_dir)!r}), "FishBody")
        body.initialise()
        model = next(o for o in gc.get_objects() if isinstance(o, Fmi2Slave) and o.instance_name == "fishbody")
        def broken(t, h):
            raise RuntimeError("a bug")
        model.advance = broken
        assert body.status("doStep", 0.0, 0.01) == FATAL
        assert body.last()[:2] == (FATAL, "logStatusFatal") and body.last()[2] == (
            "fishbody: fmi2DoStep: the model raised RuntimeError: a bug"), body.last()
        assert body.status("doStep", 0.0, 0.01) == ERROR
        body.free()
        print("freed")
        exit_without_finalizers(0)
        """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "freed", done.stderr[-2000:]


def test_a_state_restored_after_an_error_resumes_stepping(host):
    """FMI 2.0 2.1.3: after fmi2Error a state saved before may be restored."""
    body = host()
    assert body.initialise() == OK
    saved = body.slave.getFMUState()
    assert body.status("doStep", 0.0, -1.0) == ERROR
    body.slave.setFMUState(saved)
    assert body.status("doStep", 0.0, 0.01) == OK
    body.slave.freeFMUState(saved)


def test_bytes_that_are_no_state_are_refused_and_a_fatal_instance_is_freed_without_a_crash(fmu_dir):
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from pathlib import Path
        from fmi_host import Host, ERROR, FATAL
        from orchestrator.process import exit_without_finalizers
        body = Host(Path({str(fmu_dir)!r}), "FishBody")
        body.initialise()
        assert body.status("deSerializeFMUstate", b"garbage") == ERROR
        assert "not a state of this FMU" in body.last()[2]
        body.status("reset"); body.initialise()
        assert body.status("deSerializeFMUstate", bytes([4]) + b"{{not json") == FATAL
        assert body.status("doStep", 0.0, 0.01) == ERROR
        body.free()
        print("freed")
        exit_without_finalizers(0)          # as the orchestrator ends (the test above)
        """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "freed", done.stderr[-2000:]
