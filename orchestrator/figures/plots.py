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

import gc
import math
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
import numpy as np  # noqa: E402

from . import fishdraw  # noqa: E402
from ..results.metrics import FREQUENCY, column, heading, unwrapped_yaw, whole_cycles_window  # noqa: E402
from ..errors import UserError  # noqa: E402
from ..results.folder import read_columns  # noqa: E402
from ..results.outputs import write_file  # noqa: E402
from .source import check_drawable, read_summary  # noqa: E402
from .workers import run_jobs  # noqa: E402

SNAME = {"x": "north x", "y": "east y", "z": "depth z", "phi": "roll phi", "theta": "pitch theta",
         "psi": "yaw psi", "u": "surge u", "v": "sway v", "w": "heave w", "p": "roll rate p",
         "q": "pitch rate q", "r": "yaw rate r"}


def _save(fig, path: Path) -> Path:
    """Write the figure to `path` whole or not at all (outputs.write_file)."""
    fig.tight_layout()
    fig.set_layout_engine(None)     # tight_layout leaves a placeholder engine, for which savefig lays out twice
    try:
        write_file(path, lambda tmp: fig.savefig(tmp, dpi=100, format=path.suffix.lstrip(".")))
    finally:
        plt.close(fig)
        gc.collect()            # a figure is a reference cycle: its renderer's memory is freed only now
    return path


POINTS = 2000       # buckets of a drawn time history (a figure is 900 px wide)
FIGURE_ROWS = 200_000   # rows of results.csv the figures read at most (every k-th beyond): 8 bytes a value
FIGURE_COLUMNS = ("body.*", "propulsion.[XYZKMN]", "controller.[XYZKMN]", "propulsion.theta_*", "propulsion.tip_y",
                  "controller.e_*", "controller.tail_bias", "controller.heading", "controller.path_*",
                  "controller.pectoral_*", "controller.pitch_desired", FREQUENCY)   # what they draw


def band(t: np.ndarray, y: np.ndarray, buckets: int = POINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(first time, lowest, highest value) of each of `buckets` runs of samples, NaN
    ignored, when there are more than 2 * buckets samples; None when fewer."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if len(y) <= 2 * buckets:
        return None
    size = -(-len(y) // buckets)
    starts = t[::size]                             # at most `buckets` runs, the last one maybe shorter
    runs = np.concatenate([y, np.full(size * len(starts) - len(y), y[-1])]).reshape(len(starts), size)
    return starts, np.fmin.reduce(runs, axis=1), np.fmax.reduce(runs, axis=1)


def draw(ax, t: np.ndarray, y: np.ndarray, label: str, **style) -> None:
    """A time history: its samples as a line, or, when too many to draw one by one, its
    band (`band`) filled, every extreme kept; a line of a long oscillation is that band
    drawn stroke by stroke, which takes Agg memory in proportion to the strokes' length
    (50 MB for a 900 px figure of a wrapped yaw)."""
    drawn = band(t, y)
    if drawn is None:
        ax.plot(t, y, label=label, **style)
    else:
        style = {k: v for k, v in style.items() if k not in ("lw", "ls")}
        style["alpha"] = 0.5 * style.get("alpha", 1.0)     # bands over one another stay visible
        ax.fill_between(*drawn, label=label, linewidth=0.8, **style)      # its edge: a band of a smooth series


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
    for key, label, scale in series:
        draw(ax, column(frame, "time"), column(frame, key) * scale, label, lw=0.9)
    ax.set(xlabel="time [s]", ylabel=ylabel, title=title)
    ax.grid(True)
    ax.legend(loc="best")
    return _save(fig, out / f"{name}.png")


def position(frame, summary: dict, out: Path) -> Path:
    """Fig. 14 as three panels, each coordinate on its own scale: a zig-zag's 0.2 m of
    east beside its 20 m of north would be a flat line on a shared axis."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for ax, n in zip(axes, "xyz"):
        draw(ax, column(frame, "time"), column(frame, f"body.{n}"), SNAME[n], lw=0.9)
        ax.set(ylabel=f"{SNAME[n]} [m]")
        ax.grid(True)
    axes[0].set_title("Position (Fig. 14), each coordinate on its own scale")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, out / "position.png")


DEG = 180.0 / math.pi
COMPARABLE = 5.0    # extents within this ratio are drawn to one scale; beyond it, each on its own
FLAT = 0.05         # trajectory_3d: an axis's box at least this fraction of the longest one's


def attitude(frame, summary: dict, out: Path) -> Path:
    """Fig. 15: roll, pitch and yaw [deg]."""
    return _history(frame, out, "attitude", "Attitude, Euler angles (Fig. 15)",
                    [(f"body.{n}", SNAME[n], DEG) for n in ("phi", "theta", "psi")], "angle [deg]")


def velocity_linear(frame, summary: dict, out: Path) -> Path:
    """Fig. 16: surge, sway and heave velocity in the body frame."""
    return _history(frame, out, "velocity_linear", "Linear velocity, body frame (Fig. 16)",
                    [(f"body.{n}", SNAME[n], 1.0) for n in "uvw"], "velocity [m/s]")


def velocity_angular(frame, summary: dict, out: Path) -> Path:
    """Fig. 17: roll, pitch and yaw rates [deg/s]."""
    return _history(frame, out, "velocity_angular", "Angular velocity, body frame (Fig. 17)",
                    [(f"body.{n}", SNAME[n], DEG) for n in "pqr"], "rate [deg/s]")


def _body_load(frame, out: Path, kind: str, names: str, unit: str, fig_no: int) -> Path:
    """Figs. 20-21: the tail's and the controller's forces or moments on the body, summed."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for n in names:
        total = column(frame, f"propulsion.{n}") + column(frame, f"controller.{n}")
        draw(ax, column(frame, "time"), total, f"{n} (tail + controller)", lw=0.8)
    ax.set(xlabel="time [s]", ylabel=f"{kind[:-1]} [{unit}]", title=f"Body {kind} (Fig. {fig_no})")
    ax.grid(True)
    ax.legend(loc="best")
    return _save(fig, out / f"body_{kind}.png")


def body_forces(frame, summary: dict, out: Path) -> Path:
    return _body_load(frame, out, "forces", "XYZ", "N", 20)


def body_moments(frame, summary: dict, out: Path) -> Path:
    return _body_load(frame, out, "moments", "KMN", "N m", 21)


def position_error(frame, summary: dict, out: Path) -> Path:
    """Fig. 18: the position error of a tracking run."""
    return _history(frame, out, "position_error", "Position error, reference - actual (Fig. 18)",
                    [(f"controller.e_{n}", SNAME[n], 1.0) for n in "xyz"], "error [m]")


def attitude_error(frame, summary: dict, out: Path) -> Path:
    """Fig. 19: the attitude error of a tracking run [deg]."""
    return _history(frame, out, "attitude_error", "Attitude error, reference - actual (Fig. 19)",
                    [(f"controller.e_{n}", SNAME[n], DEG) for n in ("phi", "theta", "psi")], "error [deg]")


def surge_speed(frame, summary: dict, out: Path) -> Path:
    """The surge velocity through the water (u_r, the metrics' speed) and over the ground (u),
    with the cycle mean of each."""
    fig, ax = plt.subplots(figsize=(9, 4))
    window = whole_cycles_window(frame)
    t = column(frame, "time")
    for name, label, colour in (("body.u_r", "through the water u_r", "tab:blue"),
                                ("body.u", "over the ground u", "tab:grey")):
        speed = column(frame, name)
        mean = speed[window].mean()
        draw(ax, t, speed, f"surge velocity {label}", lw=0.8, color=colour)
        ax.plot(t[window][[0, -1]], [mean, mean], "--", color=colour, zorder=3, label=f"cycle mean {mean:.3f} m/s")
    ax.set(xlabel="time [s]", ylabel="surge velocity [m/s]", title="Forward propulsion (paper Fig. 22)")
    ax.grid(True)
    _legend_below(ax, ncol=2)
    return _save(fig, out / "surge_speed.png")


def _legend_below(ax, ncol: int) -> None:
    """The legend under the axes, off the data ('best' ignores the filled bands of `draw`)."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, fontsize=8, frameon=False)


def _outline_ned(fish: dict, frame, i: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The hull and the tail chain of row `i` in the NED frame."""
    theta = [column(frame, f"propulsion.theta_{k}")[i] for k in range(1, len(fish.link_lengths) + 1)]
    x, y, psi = (column(frame, f"body.{n}")[i] for n in ("x", "y", "psi"))
    place = lambda xb, yb: fishdraw.to_ned(xb, yb, x, y, psi)  # noqa: E731
    return [place(*fishdraw.hull_outline(fish)), place(*fishdraw.tail_chain(fish, theta))]


def track(frame, summary: dict, out: Path) -> Path:
    """Top view with the fish drawn every few seconds; manoeuvre distances annotated."""
    fish = fishdraw.run_fish(summary)
    fig, ax = plt.subplots(figsize=(7, 7))
    times, x, y = column(frame, "time"), column(frame, "body.x"), column(frame, "body.y")
    ax.plot(*thinned(y, x), lw=0.8, color="tab:blue", label="track (CG)")
    every = max(1, int(round(len(times) / 12)))
    for i in range(0, len(times), every):           # the last one drawn is the inset's, if there is one
        hull, tail = _outline_ned(fish, frame, i)
        ax.fill(hull[1], hull[0], color="tab:orange", alpha=0.5, lw=0)
        ax.plot(tail[1], tail[0], color="tab:red", lw=1.2)
        ax.annotate(f"{times[i]:.0f} s", (y[i], x[i]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.plot(y[0], x[0], "go", label="start")
    metrics = summary.get("metrics", {})
    notes = [f"{label} {metrics[key]:.2f} m" for key, label in
             (("advance_m", "advance"), ("transfer_m", "transfer"), ("tactical_diameter_m", "tactical diameter"),
              ("steady_turning_radius_m", "steady radius")) if isinstance(metrics.get(key), float)]
    if notes:
        ax.text(0.02, 0.02, "\n".join(notes), transform=ax.transAxes, fontsize=9,
                bbox=dict(facecolor="white", alpha=0.8))
    east, north = np.ptp(y), np.ptp(x)
    title = "Track, top view (Figs. 23, 25)"
    if max(east, north) <= COMPARABLE * max(min(east, north), 1e-9):
        ax.set(xlabel="east y [m]", ylabel="north x [m]", title=title)
        ax.set_aspect("equal", adjustable="datalim")
    else:                                           # a 0.2 m zig-zag over 20 m: a straight line to scale
        ax.set(xlabel="east y [m], own scale", ylabel="north x [m], own scale",
               title=f"{title}\nnot to scale: east {east:.3g} m and north {north:.3g} m each on its own axis")
    ax.grid(True)
    ax.legend(loc="best")
    extent = max(north, east)
    if extent > INSET_LENGTHS * 2 * fish.semi_length:       # the fish drawn above are specks: one to scale
        _fish_inset(ax, hull, tail, (y[i], x[i]), 2 * fish.semi_length, times[i])
    return _save(fig, out / "track.png")


INSET_LENGTHS = 15      # a track longer than this many hull lengths gets an inset of the fish to scale


def _fish_inset(ax, hull, tail, centre: tuple[float, float], reach: float, t: float) -> None:
    """An inset in the lower right corner: the fish's hull and tail (NED outlines) to scale,
    `reach` [m] around its CG `centre` (east, north) [m], at time t [s]."""
    inset = ax.inset_axes([0.62, 0.06, 0.34, 0.34])
    inset.fill(hull[1], hull[0], color="tab:orange", alpha=0.6, lw=0)
    inset.plot(tail[1], tail[0], color="tab:red", lw=1.5)
    inset.set(xlim=(centre[0] - reach, centre[0] + reach), ylim=(centre[1] - reach, centre[1] + reach))
    inset.set_aspect("equal")
    inset.set_title(f"the fish at {t:.0f} s, to scale", fontsize=8)
    inset.tick_params(labelsize=7)


def trajectory_3d(frame, summary: dict, out: Path) -> Path:
    """The CG's path in 3D, every axis on one scale (matplotlib stretches each to its box
    unless told: a 0.2 m zig-zag over 20 m came out as a lawn-mower). An axis the path
    hardly spans is widened to FLAT of the longest, centred on the path, and the title says
    which, with each extent the path spans."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    path = thinned(*(column(frame, f"body.{n}") for n in "yxz"))
    ax.plot(*path, lw=1.0)
    extents = [float(np.ptp(c)) for c in path]
    boxes = [max(e, FLAT * max(max(extents), 1e-9)) for e in extents]
    for set_limits, axis, c, box in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), (ax.xaxis, ax.yaxis, ax.zaxis),
                                        path, boxes):
        middle = 0.5 * (float(np.min(c)) + float(np.max(c)))
        set_limits(middle - box / 2, middle + box / 2)
        axis.set_major_locator(MaxNLocator(max(2, round(8 * box / max(boxes)))))   # ticks as far apart on each
    ax.set_box_aspect(boxes)
    names = ("east", "north", "depth")
    widened = [name for name, e, box in zip(names, extents, boxes) if box > e]
    scale = "one scale" + (f", {' and '.join(widened)} widened to {FLAT:.0%} of the longest" if widened else "")
    ax.set(xlabel="east y [m]", ylabel="north x [m]", zlabel="depth z [m]",
           title="3D trajectory (Figs. 8-9), " + scale + "\n" + ", ".join(
               f"{name} {e:.3g} m" for name, e in zip(names, extents)))
    ax.invert_zaxis()
    return _save(fig, out / "trajectory_3d.png")


def tail(frame, summary: dict, out: Path) -> Path:
    """Joint angles, tail-tip lateral displacement and thrust over the last three cycles."""
    f = float(column(frame, FREQUENCY)[-1]) if FREQUENCY in frame else 0.0
    span = 3.0 / f if f > 0 else 3.0
    t = column(frame, "time")
    last = t >= t[-1] - span
    joints = [c for c in frame if c.startswith("propulsion.theta_")]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for c in joints:
        axes[0].plot(t[last], np.degrees(column(frame, c)[last]), label=c.split(".")[1])
    axes[1].plot(t[last], column(frame, "propulsion.tip_y")[last], color="tab:purple")
    thrust = column(frame, "propulsion.X")[last]
    axes[2].plot(t[last], thrust, color="tab:green", label="instantaneous")
    axes[2].axhline(thrust.mean(), color="k", ls="--", lw=0.8, label="mean")
    axes[0].set(ylabel="joint angle [deg]", title="Tail over the last three cycles")
    axes[1].set(ylabel="tip lateral y [m]")
    axes[2].set(xlabel="time [s]", ylabel="trailing-edge thrust X [N]")
    for ax in axes:
        ax.grid(True)
    for ax in (axes[0], axes[2]):
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)     # beside the data
    return _save(fig, out / "tail.png")


def zigzag(frame, summary: dict, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4))
    yaw = np.degrees(unwrapped_yaw(frame))
    course = np.degrees(heading(frame))
    t = column(frame, "time")
    draw(ax, t, yaw - yaw[0], "yaw change", lw=0.6, alpha=0.6)
    draw(ax, t, course - course[0], "heading change (tail-beat mean)", lw=1.5)
    draw(ax, t, np.degrees(column(frame, "controller.tail_bias")), "tail bias")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title="20/20 zig-zag: yaw and tail bias (Figs. 24-25)")
    ax.grid(True)
    _legend_below(ax, ncol=3)
    return _save(fig, out / "zigzag.png")


def path(frame, summary: dict, out: Path) -> Path:
    """Waypoint following: the waypoints, the legs between them and the track in a top view
    with the current's direction, and the cross-track error over time."""
    from robofish.controller import parse_waypoints
    parameters = summary.get("parameters", {})
    waypoints = parse_waypoints(str(parameters.get("controller.waypoints", "")))
    fig, (top, error, depth) = plt.subplots(3, 1, figsize=(8, 12), gridspec_kw={"height_ratios": [3, 1, 1]})
    x, y = column(frame, "body.x"), column(frame, "body.y")
    legs_x, legs_y = np.concatenate([[x[0]], waypoints[:, 0]]), np.concatenate([[y[0]], waypoints[:, 1]])
    top.plot(legs_y, legs_x, "--", color="tab:grey", lw=1.0, label="path")
    top.plot(*thinned(y, x), color="tab:blue", lw=1.0, label="track (CG)")
    top.plot(waypoints[:, 1], waypoints[:, 0], "o", color="tab:red", label="waypoints")
    for i, (north, east) in enumerate(waypoints[:, :2], start=1):
        top.annotate(str(i), (east, north), xytext=(5, 5), textcoords="offset points", fontsize=8)
    top.plot(y[0], x[0], "go", label="start")
    speed = float(parameters.get("current.current_speed", 0.0))
    if speed > 0.0:
        direction = float(parameters.get("current.current_direction", math.pi / 2))
        top.annotate(f"current {speed:.2f} m/s", xy=(0.85 + 0.08 * math.sin(direction), 0.1 + 0.08 * math.cos(direction)),
                     xytext=(0.85, 0.1), xycoords="axes fraction", textcoords="axes fraction", ha="center",
                     fontsize=8, arrowprops=dict(arrowstyle="->"))
    metrics = summary.get("metrics", {})
    notes = [f"{label} {metrics[key]:.2f} {unit}" for key, label, unit in
             (("cross_track_error_rms_m", "cross-track RMS", "m"), ("cross_track_error_max_m", "max", "m"),
              ("depth_error_rms_m", "depth RMS", "m"), ("path_time_s", "path time", "s"))
             if isinstance(metrics.get(key), float)]
    if "waypoints_reached" in metrics:
        notes.append(f"reached {metrics['waypoints_reached']} of {metrics.get('waypoints_total')}")
    if metrics.get("waypoints_unreachable"):
        notes.append(f"given up as unreachable {metrics['waypoints_unreachable']}")
    top.text(0.02, 0.02, "\n".join(notes), transform=top.transAxes, fontsize=9, bbox=dict(facecolor="white", alpha=0.8))
    top.set(xlabel="east y [m]", ylabel="north x [m]", title="Waypoint following with the tail")
    top.set_aspect("equal", adjustable="datalim")
    top.grid(True)
    top.legend(loc="upper right", fontsize=8)
    t = column(frame, "time")
    on_path = column(frame, "controller.path_target") <= len(waypoints)
    draw(error, t[on_path], column(frame, "controller.path_cross_track")[on_path], "cross-track error", lw=0.9)
    error.set(xlabel="time [s]", ylabel="cross-track error [m]", title="Cross-track error (positive: starboard of the leg)")
    error.grid(True)
    z = column(frame, "body.z")
    if "controller.path_depth_error" in frame:
        depth.plot(*thinned(t[on_path], (z + column(frame, "controller.path_depth_error"))[on_path]), "--",
                   color="tab:grey", lw=1.0, label="path")
    draw(depth, t, z, "fish (CG)", lw=0.9, color="tab:blue")
    depth.invert_yaxis()
    depth.set(xlabel="time [s]", ylabel="depth [m]", title="Depth (down)")
    depth.grid(True)
    depth.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "path.png")


FIN_COMMANDS = [f"controller.pectoral_{side}_incidence" for side in ("port", "starboard")]


def fins(frame, summary: dict, out: Path) -> Path:
    """Roll and pitch with their references, depth, and the pectoral fins' incidences: the
    manoeuvres the fins make."""
    t = column(frame, "time")
    fig, (angles, depth, incidence) = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for name, colour in (("phi", "tab:blue"), ("theta", "tab:orange")):
        measured = column(frame, f"body.{name}")
        draw(angles, t, DEG * measured, SNAME[name], lw=0.9, color=colour)
        draw(angles, t, DEG * (measured + column(frame, f"controller.e_{name}")), f"{SNAME[name]} reference",
             lw=0.9, ls="--", color=colour)
    depth.plot(*thinned(t, column(frame, "body.z")), lw=1.0, label="depth (CG)")
    depth.invert_yaxis()
    for name in FIN_COMMANDS:
        draw(incidence, t, DEG * column(frame, name), name.split("_")[1] + " fin", lw=0.9)
    angles.set(ylabel="angle [deg]", title="Attitude by the pectoral fins")
    depth.set(ylabel="depth [m]")
    incidence.set(xlabel="time [s]", ylabel="fin incidence [deg]")
    for ax in (angles, depth, incidence):
        ax.grid(True)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return _save(fig, out / "fins.png")


MAKERS = {"position": position, "attitude": attitude, "velocity_linear": velocity_linear,
          "velocity_angular": velocity_angular, "position_error": position_error, "attitude_error": attitude_error,
          "body_forces": body_forces, "body_moments": body_moments, "surge_speed": surge_speed, "zigzag": zigzag,
          "path": path, "fins": fins, "track": track, "trajectory_3d": trajectory_3d, "tail": tail}  # figure_names.FIGURES'
COMMON = ["track", "tail", "position", "trajectory_3d", "attitude", "velocity_linear", "velocity_angular",
          "body_forces", "body_moments"]        # the slowest first: the workers end at about the same time
BY_METRICS = {"forward": ["surge_speed"], "drift": ["surge_speed"], "turning": [], "zigzag": ["zigzag"],
              "trajectory": ["position_error", "attitude_error"], "depth": ["fins"], "attitude": ["fins"],
              "path": ["path"]}


def chosen(frame, summary: dict) -> list[str]:
    """The stems of the figures a run gets: COMMON, those of its metrics, and the fins'
    when they moved."""
    stems = list(COMMON)
    for name in summary.get("scenario", {}).get("metrics", []):
        stems += [stem for stem in BY_METRICS.get(name, []) if stem not in stems]
    if "fins" not in stems and any(np.any(column(frame, c) != 0.0) for c in FIN_COMMANDS if c in frame):
        stems.append("fins")                       # the fins moved: what they did
    return stems


def all_figures(run_dir: Path, progress: bool = False) -> list[Path]:
    """Every figure for a run directory, drawn side by side in worker processes
    (figures.workers); returns their paths in the order of `chosen`. Only the columns
    drawn (FIGURE_COLUMNS) are read, once, and of a run longer than FIGURE_ROWS rows
    every k-th row (memory bounded; extremes between them lost). With `progress`, a
    terminal sees a bar once the figures take over a second. UserError for a damaged run
    folder (figures.source) or a column a figure draws that the results lack."""
    run_dir = Path(run_dir)
    frame, _ = read_columns(run_dir, FIGURE_COLUMNS, max_rows=FIGURE_ROWS)
    summary = read_summary(run_dir)
    check_drawable(frame, (), run_dir / "results.csv")

    def job(stem: str) -> Callable[[], Path]:
        def make() -> Path:
            try:
                return MAKERS[stem](frame, summary, run_dir)
            except KeyError as missing:         # metrics.column: the results have no such column
                raise UserError(f"{run_dir / 'results.csv'}: no column {missing} (the {stem} figure "
                                "draws it)") from None
        return make
    return run_jobs([job(stem) for stem in chosen(frame, summary)], "figures", progress)
