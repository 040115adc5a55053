"""Figures of a run, drawn from its run directory alone (results.csv, summary.json).

`scenario_figures` draws what the scenario is about: surge speed (paper Fig. 22),
x-y track (Figs. 9, 23), yaw and bias of the zig-zag (Figs. 24-25), position and
attitude of the trajectory test (Figs. 14-15). Angles are drawn in degrees.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import heading, unwrapped_yaw, whole_cycles_window  # noqa: E402
from .rundir import read_results  # noqa: E402


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def surge_speed(frame, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(frame["time"], frame["body.u"], lw=0.8, label="surge velocity u")
    window = whole_cycles_window(frame)
    mean = frame["body.u"][window].mean()
    ax.plot(frame["time"][window], np.full(window.sum(), mean), "r--", label=f"cycle mean {mean:.3f} m/s")
    ax.set(xlabel="time [s]", ylabel="surge velocity u [m/s]", title="Forward propulsion (paper Fig. 22)")
    ax.grid(True)
    ax.legend()
    return _save(fig, out / "surge_speed.png")


def track(frame, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(frame["body.y"], frame["body.x"], lw=1.0)
    ax.plot(frame["body.y"].iloc[0], frame["body.x"].iloc[0], "go", label="start")
    ax.plot(frame["body.y"].iloc[-1], frame["body.x"].iloc[-1], "rs", label="end")
    ax.set(xlabel="east y [m]", ylabel="north x [m]", title="Track, top view")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    ax.legend()
    return _save(fig, out / "track.png")


def zigzag(frame, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    yaw = np.degrees(unwrapped_yaw(frame))
    course = np.degrees(heading(frame))
    ax.plot(frame["time"], yaw - yaw[0], lw=0.6, alpha=0.6, label="yaw change")
    ax.plot(frame["time"], course - course[0], lw=1.5, label="heading change (tail-beat mean)")
    ax.plot(frame["time"], np.degrees(frame["controller.tail_bias"]), label="tail bias")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title="20/20 zig-zag (paper Fig. 25)")
    ax.grid(True)
    ax.legend()
    return _save(fig, out / "zigzag.png")


def trajectory(frame, out: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    t = frame["time"]
    for n in ("x", "y", "z"):
        line, = axes[0].plot(t, frame[f"body.{n}"], label=n)
        axes[0].plot(t, frame[f"body.{n}"] + frame[f"controller.e_{n}"], "--", color=line.get_color(), lw=0.8)
    for n in ("phi", "theta", "psi"):
        value = np.unwrap(frame[f"body.{n}"].to_numpy())
        line, = axes[1].plot(t, np.degrees(value), label=n)
        axes[1].plot(t, np.degrees(value + frame[f"controller.e_{n}"].to_numpy()), "--", color=line.get_color(),
                     lw=0.8)
    axes[0].set(ylabel="position [m]", title="Trajectory test: actual (solid) and desired (dashed), Figs. 14-15")
    axes[1].set(xlabel="time [s]", ylabel="attitude [deg]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="upper right")
    return _save(fig, out / "trajectory.png")


FIGURES = {"forward": [surge_speed], "drift": [track, surge_speed], "turning": [track],
           "zigzag": [zigzag, track], "trajectory": [trajectory]}


def scenario_figures(run_dir: Path) -> list[Path]:
    """Draw the figures for the metrics the run's scenario asks for; returns their paths."""
    run_dir = Path(run_dir)
    frame, _ = read_results(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    figures = []
    for name in summary.get("scenario", {}).get("metrics", []):
        figures += [f for f in FIGURES.get(name, []) if f not in figures]
    return [figure(frame, run_dir) for figure in figures]
