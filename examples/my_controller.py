"""Heading hold by a proportional-derivative law on the yaw, with a slower tail beat
as the heading error grows (an example of a controller of your own).

Build it into an FMU and run it in place of the FishController:

    python build.py --controller examples/my_controller.py     # build/MyController.fmu
    orchestrator run examples/my_controller_run.csv

The class's interface (fmu_src/user_controller.py): `parameters` become the FMU's Real
parameters; `step` gets FishController's inputs by name (SI) every controller step and
returns outputs by name (here the tail's frequency and bias; the undulation angle
passes through from the input).
"""
import math


class Controller:
    parameters = {"kp": (1.2, "1", "bias per rad of heading error"),
                  "kd": (0.4, "s", "bias per rad/s of yaw rate"),
                  "bias_limit": (0.6, "rad", "largest bias")}

    def __init__(self, kp: float, kd: float, bias_limit: float) -> None:
        if bias_limit <= 0.0:
            raise ValueError(f"bias_limit must be > 0 rad, got {bias_limit}")
        self.kp, self.kd, self.limit = kp, kd, bias_limit

    def step(self, t: float, dt: float, inputs: dict) -> dict:
        error = (inputs["psi_ref"] - inputs["psi"] + math.pi) % (2 * math.pi) - math.pi
        bias = max(-self.limit, min(self.limit, self.kp * error - self.kd * inputs["r"]))
        frequency = inputs["frequency"] * (1.0 - 0.5 * min(1.0, abs(error) / math.pi))
        return {"tail_bias": bias, "tail_frequency": frequency, "e_psi": error}
