"""Figures of a run, drawn from its run directory alone (results.csv, summary.json), so
results of another tool with the same columns can be drawn too. PNG, labelled axes
with units; angles in degrees as a person reads them.

Every run gets the time histories of the paper's Figs. 14-21 (position, attitude,
linear and angular velocity, body forces and moments), the top-view track with the
fish's outline drawn at intervals (Figs. 23, 25), a 3D trajectory and the tail over a
few cycles; tracking runs add the errors (Figs. 18-19), forward runs the surge speed
with its cycle mean (Fig. 22), zig-zag runs yaw and bias (Figs. 24-25).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import fishdraw  # noqa: E402
from .metrics import FREQUENCY, heading, unwrapped_yaw, whole_cycles_window  # noqa: E402
from .rundir import atomic_write, read_results  # noqa: E402

SNAME = {"x": "north x", "y": "east y", "z": "depth z", "phi": "roll phi", "theta": "pitch theta",
         "psi": "yaw psi", "u": "surge u", "v": "sway v", "w": "heave w", "p": "roll rate p",
         "q": "pitch rate q", "r": "yaw rate r"}


def _save(fig, path: Path) -> Path:
    """Write the figure to `path` whole or not at all (rundir.atomic_write)."""
    fig.tight_layout()
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format=path.suffix.lstrip(".")))
    finally:
        plt.close(fig)
    return path


POINTS = 2000       # buckets of a drawn time history (a figure is 900 px wide)
FIGURE_ROWS = 500_000   # rows of results.csv the figures read at most (every k-th beyond: 1 GB a million rows less)


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) thinned for drawing: in each of `buckets` runs of samples its lowest and its
    highest, in their order, so that a long run's oscillation is drawn as its band (every
    extreme kept) at the cost of a short one's; the samples as they are when fewer."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if len(y) <= 2 * buckets:
        return t, y
    size = -(-len(y) // buckets)
    pad = size * buckets - len(y)
    runs = np.concatenate([y, np.full(pad, y[-1])]).reshape(buckets, size)
    start = np.arange(buckets) * size
    low, high = start + np.nanargmin(runs, axis=1), start + np.nanargmax(runs, axis=1)
    picks = np.minimum(np.sort(np.stack([low, high], axis=1), axis=1).ravel(), len(y) - 1)
    return t[picks], y[picks]


def thinned(*coordinates, points: int = 2 * POINTS) -> list[np.ndarray]:
    """A path (a track in space) with at most about `points` of its samples, evenly
    spaced, its last kept: a smooth path drawn the same, in a fraction of the memory."""
    arrays = [np.asarray(c, dtype=float) for c in coordinates]
    every = max(1, -(-len(arrays[0]) // points))
    picks = np.unique(np.append(np.arange(0, len(arrays[0]), every), len(arrays[0]) - 1))
    return [a[picks] for a in arrays]


def _history(frame, out: Path, name: str, title: str, series: list[tuple[str, str, float]], ylabel: str) -> Path:
    """One figure of time histories: series are (column, label, scale to the unit shown)."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for column, label, scale in series:
        ax.plot(*envelope(frame["time"].to_numpy(), frame[column].to_numpy() * scale), lw=0.9, label=label)
    ax.set(xlabel="time [s]", ylabel=ylabel, title=title)
    ax.grid(True)
    ax.legend(loc="best")
    return _save(fig, out / f"{name}.png")


def histories(frame, summary: dict, out: Path) -> list[Path]:
    """Figs. 14-17, 20-21: position, attitude, velocities, body forces and moments."""
    deg = 180.0 / math.pi
    made = [
        _history(frame, out, "position", "Position (Fig. 14)", [(f"body.{n}", SNAME[n], 1.0) for n in "xyz"],
                 "position [m]"),
        _history(frame, out, "attitude", "Attitude, Euler angles (Fig. 15)",
                 [(f"body.{n}", SNAME[n], deg) for n in ("phi", "theta", "psi")], "angle [deg]"),
        _history(frame, out, "velocity_linear", "Linear velocity, body frame (Fig. 16)",
                 [(f"body.{n}", SNAME[n], 1.0) for n in "uvw"], "velocity [m/s]"),
        _history(frame, out, "velocity_angular", "Angular velocity, body frame (Fig. 17)",
                 [(f"body.{n}", SNAME[n], deg) for n in "pqr"], "rate [deg/s]"),
    ]
    for kind, names, unit, fig_no in (("forces", "XYZ", "N", 20), ("moments", "KMN", "N m", 21)):
        fig, ax = plt.subplots(figsize=(9, 4))
        for n in names:
            total = frame[f"propulsion.{n}"].to_numpy() + frame[f"controller.{n}"].to_numpy()
            ax.plot(*envelope(frame["time"].to_numpy(), total), lw=0.8, label=f"{n} (tail + controller)")
        ax.set(xlabel="time [s]", ylabel=f"{kind[:-1]} [{unit}]", title=f"Body {kind} (Fig. {fig_no})")
        ax.grid(True)
        ax.legend(loc="best")
        made.append(_save(fig, out / f"body_{kind}.png"))
    return made


def errors(frame, summary: dict, out: Path) -> list[Path]:
    """Figs. 18-19: position and attitude errors of a tracking run."""
    deg = 180.0 / math.pi
    return [_history(frame, out, "position_error", "Position error, reference - actual (Fig. 18)",
                     [(f"controller.e_{n}", SNAME[n], 1.0) for n in "xyz"], "error [m]"),
            _history(frame, out, "attitude_error", "Attitude error, reference - actual (Fig. 19)",
                     [(f"controller.e_{n}", SNAME[n], deg) for n in ("phi", "theta", "psi")], "error [deg]")]


def surge_speed(frame, summary: dict, out: Path) -> list[Path]:
    """The surge velocity through the water (u_r, the metrics' speed) and over the ground (u),
    with the cycle mean of each."""
    fig, ax = plt.subplots(figsize=(9, 4))
    window = whole_cycles_window(frame)
    for column, label, colour in (("body.u_r", "through the water u_r", "tab:blue"),
                                  ("body.u", "over the ground u", "tab:grey")):
        mean = frame[column][window].mean()
        ax.plot(*envelope(frame["time"].to_numpy(), frame[column].to_numpy()), lw=0.8, color=colour,
                label=f"surge velocity {label}")
        ax.plot(frame["time"][window], np.full(window.sum(), mean), "--", color=colour,
                label=f"cycle mean {mean:.3f} m/s")
    ax.set(xlabel="time [s]", ylabel="surge velocity [m/s]", title="Forward propulsion (paper Fig. 22)")
    ax.grid(True)
    ax.legend(fontsize=8)
    return [_save(fig, out / "surge_speed.png")]


def _outline_ned(fish: dict, row) -> list[tuple[np.ndarray, np.ndarray]]:
    theta = [row[f"propulsion.theta_{i}"] for i in range(1, len(fish.link_lengths) + 1)]
    place = lambda xb, yb: fishdraw.to_ned(xb, yb, row["body.x"], row["body.y"], row["body.psi"])  # noqa: E731
    return [place(*fishdraw.hull_outline(fish)), place(*fishdraw.tail_chain(fish, theta))]


def track(frame, summary: dict, out: Path) -> list[Path]:
    """Top view with the fish drawn every few seconds; manoeuvre distances annotated."""
    fish = fishdraw.run_fish(summary)
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(*thinned(frame["body.y"], frame["body.x"]), lw=0.8, color="tab:blue", label="track (CG)")
    times = frame["time"].to_numpy()
    every = max(1, int(round(len(frame) / 12)))
    for i in range(0, len(frame), every):
        hull, tail = _outline_ned(fish, frame.iloc[i])
        ax.fill(hull[1], hull[0], color="tab:orange", alpha=0.5, lw=0)
        ax.plot(tail[1], tail[0], color="tab:red", lw=1.2)
        ax.annotate(f"{times[i]:.0f} s", (frame["body.y"].iloc[i], frame["body.x"].iloc[i]), fontsize=7,
                    xytext=(4, 4), textcoords="offset points")
    ax.plot(frame["body.y"].iloc[0], frame["body.x"].iloc[0], "go", label="start")
    notes = [f"{label} {summary[key]:.2f} m" for key, label in
             (("advance_m", "advance"), ("transfer_m", "transfer"), ("tactical_diameter_m", "tactical diameter"),
              ("steady_turning_radius_m", "steady radius")) if isinstance(summary.get(key), float)]
    if notes:
        ax.text(0.02, 0.02, "\n".join(notes), transform=ax.transAxes, fontsize=9,
                bbox=dict(facecolor="white", alpha=0.8))
    ax.set(xlabel="east y [m]", ylabel="north x [m]", title="Track, top view (Figs. 23, 25)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    ax.legend(loc="upper right")
    return [_save(fig, out / "track.png")]


def trajectory_3d(frame, summary: dict, out: Path) -> list[Path]:
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*thinned(frame["body.y"], frame["body.x"], frame["body.z"]), lw=1.0)
    ax.set(xlabel="east y [m]", ylabel="north x [m]", zlabel="depth z [m]", title="3D trajectory (Figs. 8-9)")
    ax.invert_zaxis()
    return [_save(fig, out / "trajectory_3d.png")]


def tail(frame, summary: dict, out: Path) -> list[Path]:
    """Joint angles, tail-tip lateral displacement and thrust over the last three cycles."""
    f = float(frame[FREQUENCY].iloc[-1]) if FREQUENCY in frame else 0.0
    span = 3.0 / f if f > 0 else 3.0
    last = frame[frame["time"] >= frame["time"].iloc[-1] - span]
    joints = [c for c in frame.columns if c.startswith("propulsion.theta_")]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for c in joints:
        axes[0].plot(last["time"], np.degrees(last[c]), label=c.split(".")[1])
    axes[1].plot(last["time"], last["propulsion.tip_y"], color="tab:purple")
    axes[2].plot(last["time"], last["propulsion.X"], color="tab:green", label="instantaneous")
    axes[2].axhline(last["propulsion.X"].mean(), color="k", ls="--", lw=0.8, label="mean")
    axes[0].set(ylabel="joint angle [deg]", title="Tail over the last three cycles")
    axes[1].set(ylabel="tip lateral y [m]")
    axes[2].set(xlabel="time [s]", ylabel="trailing-edge thrust X [N]")
    for ax in axes:
        ax.grid(True)
    axes[0].legend(loc="upper right", ncol=len(joints))
    axes[2].legend(loc="upper right")
    return [_save(fig, out / "tail.png")]


def zigzag(frame, summary: dict, out: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=(9, 4))
    yaw = np.degrees(unwrapped_yaw(frame))
    course = np.degrees(heading(frame))
    t = frame["time"].to_numpy()
    ax.plot(*envelope(t, yaw - yaw[0]), lw=0.6, alpha=0.6, label="yaw change")
    ax.plot(*envelope(t, course - course[0]), lw=1.5, label="heading change (tail-beat mean)")
    ax.plot(*envelope(t, np.degrees(frame["controller.tail_bias"].to_numpy())), label="tail bias")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title="20/20 zig-zag: yaw and tail bias (Figs. 24-25)")
    ax.grid(True)
    ax.legend()
    return [_save(fig, out / "zigzag.png")]


COMMON = [histories, track, trajectory_3d, tail]
BY_METRICS = {"forward": [surge_speed], "drift": [surge_speed], "turning": [], "zigzag": [zigzag],
              "trajectory": [errors]}


def all_figures(run_dir: Path) -> list[Path]:
    """Every figure for a run directory; returns their paths. Of a run longer than
    FIGURE_ROWS rows every k-th row is drawn (memory bounded; extremes between them lost)."""
    run_dir = Path(run_dir)
    frame, _ = read_results(run_dir, max_rows=FIGURE_ROWS)
    summary = json.loads((run_dir / "summary.json").read_text())
    figures = list(COMMON)
    for name in summary.get("scenario", {}).get("metrics", []):
        figures += [f for f in BY_METRICS.get(name, []) if f not in figures]
    return [path for figure in figures for path in figure(frame, summary, run_dir)]
