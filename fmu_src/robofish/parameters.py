"""Frozen parameter records of the fish, the water and the propulsion, with units.

Every field carries its unit, a one-line description and its physical range in the
field metadata. `check` enforces the ranges; `flatten` and `unflatten` turn a record
into the flat scalar names that the FMUs expose (a tuple field such as the tail link
lengths becomes `link_1_length`, `link_2_length`, ...).

The default fish is a 0.45 m robotic common carp (Cyprinus carpio). The paper gives
no dimensions; these are chosen for a robot of carp proportions (hull length
2/3 of the total length, hull fineness 2a/2b = 3.3, four tail links plus a caudal fin
of span 0.22 L), with a CB 5 mm above the CG as in the paper's section II.H.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any


def spec(default: Any, unit: str, doc: str, lo: float | None = None,
         hi: float | None = None, lo_open: bool = True, hi_open: bool = True,
         item_name: str | None = None) -> Any:
    """A dataclass field with unit, description and range [lo, hi] (open by default)."""
    return field(default=default, metadata=dict(
        unit=unit, doc=doc, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
        item_name=item_name))


def _out_of_range(value: float, meta: dict) -> str | None:
    """The range violated by `value`, as text, or None when it is inside."""
    lo, hi = meta["lo"], meta["hi"]
    if not math.isfinite(value):
        return "a finite number"
    if lo is not None and (value <= lo if meta["lo_open"] else value < lo):
        return f"{'>' if meta['lo_open'] else '>='} {lo:g} {meta['unit']}".rstrip()
    if hi is not None and (value >= hi if meta["hi_open"] else value > hi):
        return f"{'<' if meta['hi_open'] else '<='} {hi:g} {meta['unit']}".rstrip()
    return None


def check(record: Any) -> None:
    """Raise ValueError naming the first field of `record` outside its range."""
    for name, value, meta in flatten(record):
        wanted = _out_of_range(float(value), meta)
        if wanted is not None:
            raise ValueError(f"parameter {name} must be {wanted}, got {value!r}")


def flatten(record: Any) -> list[tuple[str, float, dict]]:
    """(flat name, value, metadata) of every scalar in a parameter record."""
    rows = []
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if isinstance(value, tuple):
            for i, item in enumerate(value, start=1):
                rows.append((f.metadata["item_name"].format(i), item, f.metadata))
        else:
            rows.append((f.name, value, f.metadata))
    return rows


def unflatten(cls: type, values: dict[str, float]) -> Any:
    """Build a record of type `cls` from flat names (missing names keep defaults)."""
    kwargs = {}
    for f in dataclasses.fields(cls):
        default = f.default
        if isinstance(default, tuple):
            names = [f.metadata["item_name"].format(i) for i in range(1, len(default) + 1)]
            kwargs[f.name] = tuple(float(values.get(n, d)) for n, d in zip(names, default))
        else:
            kwargs[f.name] = type(default)(values.get(f.name, default))
    return cls(**kwargs)


class Checked:
    """Base of the parameter records: every field is range-checked on construction."""

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class Water(Checked):
    """The water the fish swims in (fresh water at 20 degC by default)."""
    water_density: float = spec(998.2, "kg/m3", "water density", lo=0.0)
    kinematic_viscosity: float = spec(1.004e-6, "m2/s", "kinematic viscosity of water", lo=0.0)
    gravity: float = spec(9.81, "m/s2", "acceleration of gravity", lo=0.0)


@dataclass(frozen=True)
class Fish(Checked):
    """Geometry and mass of the fish: prolate-ellipsoid hull, tail links, fins."""
    nose_length: float = spec(0.07, "m", "length of the head from snout to gill line", lo=0.0)
    body_length: float = spec(0.23, "m", "hull length behind the nose; hull length 2a = nose + body", lo=0.0)
    body_radius: float = spec(0.045, "m", "hull radius b = c (semi-axes b, c of the ellipsoid)", lo=0.0)
    link_lengths: tuple[float, ...] = spec(
        (0.035, 0.030, 0.025, 0.020), "m", "tail link length, link 1 at the hull's rear tip",
        lo=0.0, item_name="link_{}_length")
    fin_span: float = spec(0.10, "m", "caudal fin span (height of the trailing edge)", lo=0.0)
    fin_chord: float = spec(0.04, "m", "caudal fin chord, behind the last link", lo=0.0)
    density: float = spec(998.2, "kg/m3", "mean density of the fish (mass = density x hull volume)", lo=0.0)
    cb_height: float = spec(0.005, "m", "height of the centre of buoyancy above the centre of gravity",
                            lo=0.0, lo_open=False)
    dorsal_fin_area: float = spec(0.004, "m2", "dorsal fin area (vertical, at mid-hull)", lo=0.0, lo_open=False)
    pectoral_fin_area: float = spec(0.003, "m2", "both pectoral fins' area (horizontal, behind the nose)",
                                    lo=0.0, lo_open=False)
    crossflow_drag_coefficient: float = spec(
        1.0, "1", "cross-flow drag coefficient of hull strips (circular section, subcritical; Hoerner 1965 ch. 3)",
        lo=0.0, lo_open=False)
    fin_drag_coefficient: float = spec(
        1.17, "1", "normal drag coefficient of a fin (flat plate, Hoerner 1965 ch. 3)", lo=0.0, lo_open=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.body_radius >= self.semi_length:
            raise ValueError(
                f"parameter body_radius ({self.body_radius:g} m) must be smaller than half the hull length "
                f"(nose_length + body_length)/2 = {self.semi_length:g} m: the hull is a prolate ellipsoid (b < a)")

    @property
    def semi_length(self) -> float:
        """Hull semi-axis a along x [m]."""
        return 0.5 * (self.nose_length + self.body_length)

    @property
    def volume(self) -> float:
        """Hull volume 4/3 pi a b^2 [m3]."""
        return 4.0 / 3.0 * math.pi * self.semi_length * self.body_radius ** 2

    @property
    def mass(self) -> float:
        """Mass of the fish [kg]."""
        return self.density * self.volume

    @property
    def tail_length(self) -> float:
        """Length from the first tail joint to the fin's trailing edge, straight [m]."""
        return sum(self.link_lengths) + self.fin_chord

    @property
    def total_length(self) -> float:
        """Snout to trailing edge, straight [m]."""
        return 2.0 * self.semi_length + self.tail_length


@dataclass(frozen=True)
class Servo(Checked):
    """Position servo at each tail joint (hobby-servo class: 60 deg in 0.12 s)."""
    servo_natural_frequency: float = spec(2 * math.pi * 8.0, "rad/s", "servo closed-loop natural frequency",
                                          lo=0.0)
    servo_damping_ratio: float = spec(0.8, "1", "servo closed-loop damping ratio", lo=0.0)
    servo_max_rate: float = spec(math.radians(60.0) / 0.12, "rad/s", "servo rate limit", lo=0.0)
    servo_max_angle: float = spec(math.radians(60.0), "rad", "servo angle limit", lo=0.0,
                                  hi=math.pi / 2, hi_open=False)


@dataclass(frozen=True)
class Gait(Checked):
    """Travelling body wave that shapes the joint commands (Videler & Hess 1984)."""
    wavelength_ratio: float = spec(0.95, "1", "body-wave length over total fish length (mackerel, Videler-Hess)",
                                   lo=0.0)
    envelope_c0: float = spec(0.02, "1", "amplitude envelope a(z) = c0 + c1 z + c2 z^2, z in body lengths")
    envelope_c1: float = spec(-0.08, "1", "amplitude envelope linear coefficient")
    envelope_c2: float = spec(0.16, "1", "amplitude envelope quadratic coefficient")


@dataclass(frozen=True)
class Thrust(Checked):
    """Lighthill elongated-body thrust at the caudal fin (Lighthill 1971).

    beta is fitted by scripts/calibrate.py on the co-simulation of scenarios/forward.csv
    (1 Hz, 42 deg -> 0.35 m/s, the paper's Fig. 22): beta = 0.0613. Lighthill's inviscid
    theory has beta near 1; the fit is 16 times lower because the model's drag is that
    of a rigid streamlined body, while a swimming fish's is several times larger
    (boundary-layer thinning, Lighthill 1971) and the tail links' own drag is not
    modelled. beta absorbs both; tests/test_calibration.py checks the fit holds."""
    virtual_mass_coefficient: float = spec(
        0.0613, "1", "beta in m_v = pi/4 rho s^2 beta; the model's one calibration coefficient, fitted so that "
        "1 Hz and 42 deg give 0.35 m/s (scripts/calibrate.py)", lo=0.0)


@dataclass(frozen=True)
class InitialState(Checked):
    """Initial pose and velocity of the body (the paper starts at 1 m depth, at rest)."""
    x_0: float = spec(0.0, "m", "initial north position")
    y_0: float = spec(0.0, "m", "initial east position")
    z_0: float = spec(1.0, "m", "initial depth (NED z, positive down)")
    phi_0: float = spec(0.0, "rad", "initial roll angle")
    theta_0: float = spec(0.0, "rad", "initial pitch angle", lo=-math.pi / 2, hi=math.pi / 2)
    psi_0: float = spec(0.0, "rad", "initial yaw angle")
    u_0: float = spec(0.0, "m/s", "initial surge velocity")
    v_0: float = spec(0.0, "m/s", "initial sway velocity")
    w_0: float = spec(0.0, "m/s", "initial heave velocity")
    p_0: float = spec(0.0, "rad/s", "initial roll rate")
    q_0: float = spec(0.0, "rad/s", "initial pitch rate")
    r_0: float = spec(0.0, "rad/s", "initial yaw rate")


@dataclass(frozen=True)
class Current(Checked):
    """Ocean current: speed and direction, plus a Gauss-Markov speed variation."""
    current_speed: float = spec(0.0, "m/s", "mean current speed", lo=0.0, lo_open=False)
    current_direction: float = spec(math.pi / 2, "rad", "direction the current flows toward, from north "
                                    "clockwise (pi/2 = toward east, +y)")
    current_vertical_angle: float = spec(0.0, "rad", "angle of the current below the horizontal",
                                         lo=-math.pi / 2, hi=math.pi / 2, lo_open=False, hi_open=False)
    gm_time_constant: float = spec(60.0, "s", "Gauss-Markov time constant of the speed variation", lo=0.0)
    gm_sigma: float = spec(0.0, "m/s", "Gauss-Markov standard deviation of the speed (0 = constant current)",
                           lo=0.0, lo_open=False)
