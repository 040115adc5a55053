"""`orchestrator analyze-video`: from top-view footage of one fish to its swimming
kinematics, and from those to a scenario that drives the virtual fish.

Pipeline: frames (frames.py) -> background model and fish mask (segment.py) ->
midline, head first (midline.py) -> per-frame measures and cycle figures
(kinematics.py). The head is the wider end (`orient`). Writes into the output folder:
kinematics.json, midline.csv (units in the header), tail_signal.png, spectrum.png,
contact_sheet.png (the detected outline, midline, head, axis, joint and tip on 12
frames) and, on request, overlay.mp4.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import UserError
from ..rundir import atomic_write
from . import MAX_PIXELS
from .frames import Footage, open_footage
from .kinematics import cycle_figures, measure, swimming_speed
from .midline import Midline, find_midline, head_first_score
from .segment import Blob, background_model, fish_mask

POINTS = 21
MAX_MISSING = 0.5
WIDTH_CLEAR = 0.15
BYTES_PER_PIXEL = 130         # measured: a 7680x4320 clip peaked at 4.2 GB
MIN_CYCLES = 2                # whole tail-beat cycles for a frequency and an angle worth reporting
SAMPLES_PER_CYCLE = 4         # frames per tail-beat cycle below which the frame rate cannot resolve it


@dataclass(frozen=True)
class Settings:
    """Analysis choices (fractions of the fish's midline length from the snout)."""
    head_fraction: float = 0.45         # anterior body taken as rigid
    pivot_fraction: float = 2.0 / 3.0    # the first tail joint of the default robotic carp
    background_window_s: float = 10.0


@dataclass
class Track:
    """Per-frame results; None where no fish was found."""
    masks: list[Blob | None]
    lines: list[Midline | None]
    centroids: list[np.ndarray | None]


def _ranges(indices: list[int]) -> str:
    """[1, 2, 3, 7] -> '1-3, 7'."""
    out, start = [], None
    for i, k in enumerate(indices):
        if start is None:
            start = k
        if i + 1 == len(indices) or indices[i + 1] != k + 1:
            out.append(f"{start}" if start == k else f"{start}-{k}")
            start = None
    return ", ".join(out)


def track(footage: Footage, roi, settings: Settings) -> Track:
    """Mask, midline (not yet oriented) and centroid of the fish in every frame."""
    background = background_model(footage.frames(roi), footage.count, footage.fps, settings.background_window_s)
    masks, lines, centroids = [], [], []
    for i, frame in enumerate(footage.frames(roi)):
        mask = fish_mask(frame, background.at(i))
        line = find_midline(mask, POINTS) if mask is not None else None
        masks.append(mask if line is not None else None)
        lines.append(line)
        centroids.append(None if line is None else mask.centroid())
    found = [i for i, line in enumerate(lines) if line is not None]
    missing = [i for i, line in enumerate(lines) if line is None]
    if not found:
        raise UserError(f"{footage.source}: no fish found in any of its {len(lines)} frames")
    if len(missing) > MAX_MISSING * len(lines):
        raise UserError(f"{footage.source}: no fish found in {len(missing)} of {len(lines)} frames "
                        f"(frames {_ranges(missing)})")
    return Track(masks, lines, centroids)


def orient(lines: list[Midline | None]) -> list[Midline | None]:
    """Head first in every midline: the wider end where the widths say so clearly (front
    and back differ by more than WIDTH_CLEAR of the largest width), else the end nearer
    the last frame's head; the whole record is turned round if most frames' widths
    disagree."""
    out, previous = [], None
    for line in lines:
        if line is None:
            out.append(None)
            continue
        score = head_first_score(line) / max(float(line.width.max()), 1e-9)
        if abs(score) > WIDTH_CLEAR or previous is None:
            line = line if score >= 0 else line.reversed()
        elif (np.linalg.norm(line.points[-1] - previous.points[0])
              < np.linalg.norm(line.points[0] - previous.points[0])):
            line = line.reversed()
        out.append(line)
        previous = line
    votes = [head_first_score(line) for line in out if line is not None]
    if np.mean(np.array(votes) >= 0) < 0.5:
        out = [None if line is None else line.reversed() for line in out]
    return out


def analyze(source: str, out_dir: Path, fps: float | None = None, scale: float | None = None,
            roi: tuple[int, int, int, int] | None = None, settings: Settings = Settings(),
            overlay_video: bool = False, max_pixels: int = MAX_PIXELS) -> dict:
    """Analyse the footage at `source`; write the outputs into `out_dir`; return kinematics.json's
    content, whose `limits` say why its figures are not to be trusted (`reliable` false):
    fewer than MIN_CYCLES whole cycles, or fewer than SAMPLES_PER_CYCLE frames a cycle."""
    footage = open_footage(source, fps)
    if roi is not None:
        x, y, w, h = roi
        if x < 0 or y < 0 or w < 16 or h < 16 or x + w > footage.width or y + h > footage.height:
            raise UserError(f"--roi {x},{y},{w},{h} is not inside the {footage.width}x{footage.height} frame "
                            "(or smaller than 16 px)")
    if scale is not None and not (math.isfinite(scale) and scale > 0):
        raise UserError(f"--scale must be a positive number of px/m, got {scale:g}")
    width, height = (roi[2], roi[3]) if roi is not None else (footage.width, footage.height)
    if width * height > max_pixels:
        raise UserError(f"{source}: frames of {width}x{height} px ({width * height / 1e6:.1f} Mpx) are more than the "
                        f"{max_pixels / 1e6:.1f} Mpx analysed at once (about {BYTES_PER_PIXEL} bytes a pixel, "
                        f"{width * height * BYTES_PER_PIXEL / 1e9:.1f} GB here): give --roi around the fish, or "
                        "--max-pixels to raise the bound")
    result = track(footage, roi, settings)
    lines = orient(result.lines)
    valid = [i for i, line in enumerate(lines) if line is not None]
    times = np.array(valid, dtype=float) / footage.fps
    measures = [measure(result.masks[i], lines[i], settings.head_fraction, settings.pivot_fraction) for i in valid]
    tip = np.array([m.tip_lateral for m in measures])
    angle = np.array([m.tail_angle for m in measures])
    lateral = np.array([m.lateral for m in measures])
    length_px = float(np.median([lines[i].length for i in valid]))
    cycles = cycle_figures(times, tip, angle, lateral, footage.fps)
    wavelength_px, wavelength_sem = cycles.wavelength_px, cycles.wavelength_sem_px
    if wavelength_px is not None:
        wavelength_px, wavelength_sem = wavelength_px * length_px, wavelength_sem * length_px
    speed, speed_sem = swimming_speed(times, np.array([result.centroids[i] for i in valid]))
    report = {
        "source": str(source), "frames": footage.count, "frames_with_fish": len(valid),
        "frames_without_fish": _ranges([i for i, line in enumerate(lines) if line is None]),
        "fps": footage.fps, "duration_s": footage.count / footage.fps,
        "frame_size_px": [footage.width, footage.height], "roi_px": list(roi) if roi else None,
        "settings": {"head_fraction": settings.head_fraction, "pivot_fraction": settings.pivot_fraction,
                     "background_window_s": settings.background_window_s},
        "cycles": cycles.cycles,
        "tail_beat_frequency_hz": cycles.frequency_spectral_hz,
        "tail_beat_frequency_uncertainty_hz": cycles.frequency_uncertainty_hz,
        "tail_beat_frequency_zero_crossing_hz": cycles.frequency_zero_crossing_hz,
        "tail_beat_frequency_zero_crossing_sem_hz": cycles.frequency_zero_crossing_sem_hz,
        "undulation_angle_deg": cycles.undulation_angle_deg,
        "undulation_angle_sem_deg": cycles.undulation_angle_sem_deg,
        "tail_amplitude_px": cycles.tail_amplitude_px, "tail_amplitude_sem_px": cycles.tail_amplitude_sem_px,
        "body_length_px": length_px,
        "body_wavelength_px": wavelength_px, "body_wavelength_sem_px": wavelength_sem,
        "body_wave_speed_px_s": None if wavelength_px is None else wavelength_px * cycles.frequency_spectral_hz,
        "swimming_speed_px_s": speed, "swimming_speed_sem_px_s": speed_sem,
        "scale_px_per_m": scale,
    }
    report["limits"] = _limits(cycles.cycles, cycles.frequency_spectral_hz, footage.fps, footage.count)
    report["reliable"] = not report["limits"]
    if scale is not None:
        for key in [k for k in report if k.endswith(("_px", "_px_s")) and k not in ("frame_size_px", "roi_px")]:
            value = report[key]
            report[key.replace("_px", "_m")] = None if value is None else value / scale
        report["swimming_speed_body_lengths_s"] = speed / length_px
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by_frame = dict(zip(valid, measures))
    _write_midline_csv(out_dir / "midline.csv", lines, result.centroids, by_frame, footage.fps, scale)
    from .figures import contact_sheet, overlay, signal_figures
    signal_figures(out_dir, times, tip, angle, cycles, report)
    contact_sheet(out_dir / "contact_sheet.png", footage, roi, result.masks, lines, by_frame)
    if overlay_video:
        overlay(out_dir / "overlay.mp4", footage, roi, result.masks, lines, by_frame)
    text = json.dumps(report, indent=2)
    atomic_write(out_dir / "kinematics.json", lambda tmp: tmp.write_text(text))
    return report


def _limits(cycles: int, frequency: float | None, fps: float, frames: int) -> list[str]:
    """Why the measured frequency and angle cannot be trusted (empty if they can)."""
    limits = []
    if cycles < MIN_CYCLES:
        limits.append(f"only {cycles} whole tail-beat cycle{'s' if cycles != 1 else ''} in {frames} frames "
                      f"({frames / fps:.2f} s): at least {MIN_CYCLES} are needed")
    if frequency is not None and frequency > 0 and fps / frequency < SAMPLES_PER_CYCLE:
        limits.append(f"{fps:g} frames a second give {fps / frequency:.1f} frames a cycle at {frequency:.3g} Hz: "
                      f"at least {SAMPLES_PER_CYCLE} are needed")
    return limits


def _write_midline_csv(path: Path, lines, centroids, by_frame: dict, fps: float, scale: float | None) -> None:
    rows = []
    for i, line in enumerate(lines):
        row = {"frame": i, "time [s]": i / fps, "fish_found": int(line is not None)}
        if line is not None:
            m = by_frame[i]
            row.update({"centroid_x [px]": centroids[i][0], "centroid_y [px]": centroids[i][1],
                        "head_x [px]": line.points[0, 0], "head_y [px]": line.points[0, 1],
                        "tip_x [px]": line.points[-1, 0], "tip_y [px]": line.points[-1, 1],
                        "axis_angle [deg]": math.degrees(m.axis_angle), "tip_lateral [px]": m.tip_lateral,
                        "tail_angle [deg]": math.degrees(m.tail_angle), "length [px]": line.length})
            if scale is not None:
                row["tip_lateral [m]"] = m.tip_lateral / scale
            for k, (x, y) in enumerate(line.points):
                row[f"midline_x_{k:02d} [px]"], row[f"midline_y_{k:02d} [px]"] = x, y
        rows.append(row)
    atomic_write(path, lambda tmp: pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.4f"))


def emit_scenario(path: Path, report: dict, source: str, fish_length_m: float | None) -> Path:
    """A forward-swimming scenario at the measured frequency and undulation angle; with a
    scale, the default fish scaled to the measured length."""
    from robofish.parameters import Fish, flatten

    frequency, angle = report["tail_beat_frequency_hz"], report["undulation_angle_deg"]
    if not report.get("reliable", True):
        raise UserError(f"no scenario from {source}: {'; '.join(report['limits'])}")
    if not (0 < angle < 90):
        raise UserError(f"the measured undulation angle {angle:.1f} deg cannot drive the model (0-90 deg)")
    lines = [f"# RoboFish scenario from the video {source}",
             f"# description = Forward swimming at the measured {frequency:.3f} Hz and {angle:.1f} deg",
             "# stop_time = 60", "# controller.mode = 3", "# metrics = forward"]
    if fish_length_m is not None:
        model = Fish()
        factor = fish_length_m / model.total_length
        lines.append(f"# the default fish scaled by {factor:.4f} to the measured length {fish_length_m:.4f} m")
        for name, value, meta in flatten(model):
            power = {"m": 1, "m2": 2}.get(meta["unit"])
            if power:
                lines.append(f"# *.{name} = {value * factor ** power:.6g}")
    lines += ["time [s],controller.frequency [Hz],controller.undulation_angle [deg]",
              f"0,{frequency:.6g},{angle:.6g}"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: tmp.write_text("\n".join(lines) + "\n"))
    return path
