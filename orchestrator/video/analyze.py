"""`orchestrator analyze-video`: from top-view footage of one fish to its swimming
kinematics, and from those to a scenario that drives the virtual fish.

Pipeline: frames (frames.py) -> background model and fish mask (segment.py) ->
midline, head first (midline.py) -> per-frame measures (kinematics.py), first with the
head's axis from the front MAX_HEAD_FRACTION: the tail tip's signal gives the swim
bouts (bouts.py) and the bouts' lateral envelope the bending point; then measured
again from the bending point -> each bout's cycle figures and the overall figures.
The head is the wider end (`orient`); a snout that keeps still marks a head-fixed
preparation (no swimming speed). Writes into the output folder: kinematics.json,
midline.csv (units in the header), tail_signal.png (bouts shaded), spectrum.png,
contact_sheet.png (the detected outline, midline, head, axis, bending point and tip on
12 frames) and, on request, overlay.mp4.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import UserError
from ..results.outputs import writable, write_file
from . import MAX_PIXELS, MIN_LENGTH_PX
from .figures import STILLS, Still
from .frames import Footage, open_footage, prefetched
from .bouts import MIN_CYCLES, Bout, beat_spans, bout_figures
from .kinematics import (JOINTED, beat_envelope, beat_phasors, bending_point, cross_sections, measure, peak_frequency,
                         recoil_pivot, repivot, slice_count, smooth_bending_point, swimming_speed)
from .midline import Midline, find_midline, head_first_score, tail_tip
from .segment import Blob, Finder, background_model

POINTS = 21
MAX_MISSING = 0.5
WIDTH_CLEAR = 0.15
BYTES_PER_PIXEL = 130         # measured: a 7680x4320 clip peaked at 4.2 GB
SAMPLES_PER_CYCLE = 4         # frames per tail-beat cycle below which the frame rate cannot resolve it
MAX_HEAD_FRACTION = 0.45      # the head's axis from at most this much of the front, and first from this (from 30 %,
#                               a robot's long rigid hull wobbled, its envelope grew from the front and the rounds
#                               settled on a bending point at 0.29 of 0.67)
MIN_HEAD_FRACTION = 0.3       # and at least this: a shorter head segment wobbles (the rounds diverged on a larva)
GRIDS = 4                     # slice grids the bending point is found on (`_bending`)
HEAD_FIXED_SPREAD = 0.05      # snout moving less than this (of the length, 5-95 % range): head-fixed


@dataclass(frozen=True)
class Settings:
    """Analysis choices (fractions of the fish's midline length from the snout); None:
    found from the footage."""
    head_fraction: float | None = None   # the front taken as rigid for the body axis (0.8 x the bending point)
    pivot_fraction: float | None = None  # where the tail angle is measured from (the bending point found)
    head_fixed: bool | None = None       # a head-restrained preparation (the snout keeps still)
    tail: str = "smooth"                 # how it bends: smooth (a fish) or jointed (a robot's links; kinematics.JOINTED)
    background_window_s: float = 10.0


@dataclass
class Track:
    """Per-frame results; None where no fish was found or it reaches the frame's edge
    (`at_edge`, partly out of view: its midline and length would be short) unless it does
    so in most frames (`edge_measured`); a few frames kept for the contact sheet (so that
    it reads no frame again)."""
    masks: list[Blob | None]
    lines: list[Midline | None]
    centroids: list[np.ndarray | None]
    stills: dict[int, "Still"]
    at_edge: list[int]           # frames where the fish touches the frame's edge
    edge_measured: bool          # ... and they are measured (most frames are such)
    without_fish: list[int]      # frames where no fish was found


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
    """Mask, midline (not yet oriented) and centroid of the fish in every frame. Frames
    where the fish touches the frame's edge are left out when it is seen whole in at least
    as many others (it swims into or out of view); a fish at the edge in most frames (a
    clip cropped tightly round it, a head held at the edge) is measured in all of them."""
    background = background_model(footage, roi, settings.background_window_s)
    find = Finder(background)
    masks, lines, centroids, stills, touching = [], [], [], {}, []
    keep = set(np.linspace(0, footage.count - 1, STILLS).astype(int))
    for i, frame in enumerate(prefetched(footage.frames(roi))):
        mask = find(i, frame)
        line = find_midline(mask, POINTS) if mask is not None else None
        masks.append(mask if line is not None else None)
        lines.append(line)
        centroids.append(None if line is None else mask.centroid())
        if line is not None and mask.reaches_edge(frame.shape):
            touching.append(i)
        if line is not None and i in keep:
            stills[i] = Still.around(frame, line)
    whole = sum(line is not None for line in lines) - len(touching)
    left_out = set(touching) if whole >= len(touching) else set()
    for i in left_out:
        masks[i] = lines[i] = centroids[i] = None
        stills.pop(i, None)
    found = [i for i, line in enumerate(lines) if line is not None]
    missing = [i for i, line in enumerate(lines) if line is None and i not in left_out]
    if not found:
        raise UserError(f"{footage.source}: no fish found in any of its {len(lines)} frames")
    if len(missing) + len(left_out) > MAX_MISSING * len(lines):
        count = f"{len(missing) + len(left_out)} of {len(lines)} frames"
        if not left_out:
            raise UserError(f"{footage.source}: no fish found in {count} (frames {_ranges(missing)})")
        raise UserError(f"{footage.source}: no whole fish in {count} (no fish in frames {_ranges(missing) or 'none'}; "
                        f"the fish reaches the frame's edge in frames {_ranges(touching)})")
    return Track(masks, lines, centroids, stills, touching, bool(touching) and not left_out, missing)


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
    """Analyse the footage at `source`; write the outputs into `out_dir` (checked before
    the analysis); return kinematics.json's content, whose `limits` say why it gives no
    headline figures (`reliable` false): no bout of MIN_CYCLES whole cycles, fewer than
    SAMPLES_PER_CYCLE frames a cycle, or a midline shorter than MIN_LENGTH_PX."""
    footage = open_footage(source, fps)
    _check(footage, source, scale, roi, max_pixels)
    writable(out_dir, f"--out {out_dir}")         # before the analysis: its work is not lost on a bad folder
    result = track(footage, roi, settings)
    lines = [None if line is None else tail_tip(line, result.masks[i])
             for i, line in enumerate(orient(result.lines))]
    valid = [i for i, line in enumerate(lines) if line is not None]
    times = np.array(valid, dtype=float) / footage.fps
    length_px = float(np.median([lines[i].length for i in valid]))

    ms, tip, spans, head_fraction, pivot_found, fit, envelope = _bending(result, lines, valid, length_px, settings,
                                                                     footage.fps)
    pivot = settings.pivot_fraction or pivot_found
    measures = [repivot(m, lines[i], pivot) for m, i in zip(ms, valid)]
    angle, lateral = np.array([m.tail_angle for m in measures]), np.array([m.lateral for m in measures])
    bouts = bout_figures(times, tip, angle, lateral, footage.fps, spans)
    if all(b.cycles is None for b in bouts):
        raise UserError(f"too few frames for one tail beat: no bout of {len(valid)} frames holds two upward zero "
                        "crossings of the tail angle")
    heads = np.array([lines[i].points[0] for i in valid])
    head_fixed = settings.head_fixed if settings.head_fixed is not None else bool(
        np.max(np.percentile(heads, 95, axis=0) - np.percentile(heads, 5, axis=0)) < HEAD_FIXED_SPREAD * length_px)
    speed, speed_sem = swimming_speed(times, np.array([result.centroids[i] for i in valid]))
    headline = _headline(bouts, length_px)
    recoil, recoil_envelope = (None, np.array([])) if head_fixed else recoil_pivot(
        np.array([lines[i].points for i in valid]), np.array([m.forward for m in measures]), spans,
        max(2, int(round(footage.fps / headline["tail_beat_frequency_hz"]))))
    report = {
        "source": str(source), "frames": footage.count, **_frame_counts(result, valid),
        "fps": footage.fps, "duration_s": footage.count / footage.fps,
        "frame_size_px": [footage.width, footage.height], "roi_px": list(roi) if roi else None,
        "preparation": "head-fixed" if head_fixed else "free-swimming",
        "settings": {"head_fraction": head_fraction, "pivot_fraction": pivot, "tail": settings.tail,
                     "background_window_s": settings.background_window_s},
        "bending_point_fraction": pivot_found,
        "bending_point_uncertainty": fit["uncertainty"],
        "bending_point_model": fit["model"],
        "bending_point_power": fit["power"],
        "bending_point_bic_margin": fit["bic_margin"],
        "bending_point_envelope_px": [float(v) for v in envelope],
        "recoil_pivot_fraction": recoil,
        "recoil_envelope_px": [float(v) for v in recoil_envelope],
        **headline,
        "body_length_px": length_px,
        "swimming_speed_px_s": None if head_fixed else speed,
        "swimming_speed_sem_px_s": None if head_fixed else speed_sem,
        "scale_px_per_m": scale,
        "bouts": [_bout_entry(b, times, result.centroids, valid, head_fixed) for b in bouts],
    }
    _qualify(report, bouts, footage.fps, len(valid), length_px)
    if scale is not None:
        _to_metres(report, scale)
        for entry in report["bouts"]:
            _to_metres(entry, scale)
        if speed is not None and not head_fixed:
            report["swimming_speed_body_lengths_s"] = speed / length_px
    _write_outputs(Path(out_dir), report, footage, roi, result, lines, dict(zip(valid, measures)),
                   (times, tip, angle, bouts), scale, overlay_video)
    return report


def _frame_counts(result: Track, valid: list[int]) -> dict:
    """kinematics.json's counts of the frames: with the fish (at the frame's edge or not),
    measured, without it, at the edge (and whether those are measured)."""
    left_out = 0 if result.edge_measured else len(result.at_edge)
    return {"frames_with_fish": len(valid) + left_out, "frames_measured": len(valid),
            "frames_without_fish": _ranges(result.without_fish),
            "frames_at_edge": _ranges(result.at_edge), "frames_at_edge_measured": result.edge_measured}


def _qualify(report: dict, bouts: list[Bout], fps: float, frames: int, length_px: float) -> None:
    """The report's limits and `reliable`; unreliable, its headline figures go to
    `unreliable_estimates` and read null."""
    report["limits"] = _limits(bouts, report["tail_beat_frequency_hz"], fps, frames, length_px)
    report["reliable"] = not report["limits"]
    if not report["reliable"]:
        report["unreliable_estimates"] = {key: report[key] for key in HEADLINE}
        report.update({key: None for key in HEADLINE})


def _write_outputs(out_dir: Path, report: dict, footage: Footage, roi, result: Track, lines, by_frame: dict,
                   signals: tuple, scale: float | None, overlay_video: bool) -> None:
    """midline.csv, the figures (signals: times, tip, angle, bouts), the overlay if asked
    for, and kinematics.json last (its presence marks a finished analysis)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_midline_csv(out_dir / "midline.csv", lines, result.centroids, by_frame, footage.fps, scale)
    from .figures import contact_sheet, overlay, signal_figures
    signal_figures(out_dir, *signals, report, scale)
    contact_sheet(out_dir / "contact_sheet.png", result.stills, result.masks, lines, by_frame)
    if overlay_video:
        overlay(out_dir / "overlay.mp4", footage, roi, result.masks, lines, by_frame)
    text = json.dumps(report, indent=2)
    write_file(out_dir / "kinematics.json", lambda tmp: tmp.write_text(text))


HEADLINE = ("tail_beat_frequency_hz", "tail_beat_frequency_uncertainty_hz", "tail_beat_frequency_zero_crossing_hz",
            "undulation_angle_deg", "undulation_angle_sem_deg", "tail_amplitude_px", "tail_amplitude_sem_px",
            "body_wavelength_px", "body_wave_speed_px_s")


def _bending(result: Track, lines, valid: list[int], length: float, settings: Settings, fps: float):
    """Each frame's measures (the tail angle still from mid-length), the tail tip's
    signal, the bouts, the head fraction used, the bending point, its uncertainty and
    the envelope: the head's axis from in front of the bending point, found with that
    axis (from MAX_HEAD_FRACTION, at most three rounds, until the fraction moves under
    0.02); the body's slices cut from the median midline `length` [px] through the
    fish's core (the mask's fringe carries a turned fin's blurred lobes forward into the
    slices in front of the fin) and, for a smooth tail, gated by its midline
    (kinematics.cross_sections). A fish's bending point is found on the beat's envelope
    (kinematics.smooth_bending_point), a robot's joint on the envelope's standard
    deviation (kinematics.bending_point). Either is the median of GRIDS estimates, each on
    the slices moved back by another 1/GRIDS of a slice (on one grid it jumped by two
    slices when the length changed by a third of one); the uncertainty is the larger of
    the onset's interval (median over the grids) and half their range."""
    head_fraction = settings.head_fraction or MAX_HEAD_FRACTION
    count = slice_count(length)
    for _ in range(3):
        ms = [measure(result.masks[i], lines[i], head_fraction, 0.5) for i in valid]
        tip = np.array([m.tip_lateral for m in ms])
        spans = beat_spans(tip, fps)
        active = np.concatenate([np.arange(first, last) for first, last in spans])
        ahead = float(np.median([m.snout_ahead for m in ms]))       # one snout for every frame's slices
        sections = np.array([cross_sections(result.masks[valid[k]].pixels(core=True), ms[k], ahead, length, count,
                                            lines[valid[k]] if settings.tail == "smooth" else None, GRIDS)
                             for k in active])                      # (frames, grids, slices)
        arc = np.linspace(0.0, 1.0, count)
        grids = [arc + g / (GRIDS * (count - 1)) for g in range(GRIDS)]
        if settings.tail == "smooth":
            times, rows = np.array(valid, dtype=float)[active] / fps, np.cumsum([0] + [b - a for a, b in spans])
            bouts = [(rows[k], rows[k + 1], peak_frequency(tip[a:b], fps)) for k, (a, b) in enumerate(spans)]
            envelopes = [beat_envelope(*beat_phasors(sections[:, g], times, bouts)) for g in range(GRIDS)]
            onsets = [smooth_bending_point(e, x) for e, x in zip(envelopes, grids)]
            found, interval = [o.fraction for o in onsets], float(np.median([o.uncertainty for o in onsets]))
            models = [o.model for o in onsets]
            fit = {"model": max(set(models), key=models.count), "power": float(np.median([o.power for o in onsets])),
                   "bic_margin": float(np.median([o.bic_margin for o in onsets]))}
        else:
            pairs = [bending_point(sections[:, g], grids[g]) for g in range(GRIDS)]
            envelopes, found, interval = [e for _, e in pairs], [p for p, _ in pairs], 0.0
            fit = {"model": "jointed", "power": JOINTED[3][0], "bic_margin": None}
        pivot_found = float(np.median(found))
        fitting = settings.head_fraction or float(np.clip(0.8 * (settings.pivot_fraction or pivot_found),
                                                          MIN_HEAD_FRACTION, MAX_HEAD_FRACTION))
        if abs(fitting - head_fraction) < 0.02:
            break
        head_fraction = fitting
    fit["uncertainty"] = max(interval, float(np.ptp(found)) / 2)
    return ms, tip, spans, head_fraction, pivot_found, fit, envelopes[0]


def _check(footage: Footage, source: str, scale, roi, max_pixels: int) -> None:
    """UserError for an roi outside the frame, a bad scale or frames too large."""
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


def _headline(bouts: list[Bout], length_px: float) -> dict:
    """The overall figures: cycle-weighted means over the counted bouts (over every bout
    with a beat when none counts: an estimate), standard errors combined as
    sqrt(sum w^2 se^2) / sum w."""
    counted = [b for b in bouts if b.counted] or [b for b in bouts if b.cycles is not None]
    weights = np.array([b.cycles.cycles for b in counted], dtype=float)

    def combined(name):
        values = [getattr(b.cycles, name) for b in counted]
        if not counted or any(v is None for v in values):
            return None
        return float(np.sqrt(np.dot(weights ** 2, np.square(values))) / weights.sum())
    def weighted(name):
        values = [getattr(b.cycles, name) for b in counted]
        return None if not counted or any(v is None for v in values) else float(np.dot(weights, values) / weights.sum())
    wavelength = weighted("wavelength_px")
    frequency = weighted("frequency_spectral_hz")
    return {
        "cycles": int(sum(b.cycles.cycles for b in bouts if b.counted)),
        "bouts_counted": sum(b.counted for b in bouts),
        "tail_beat_frequency_hz": frequency,
        "tail_beat_frequency_uncertainty_hz": combined("frequency_uncertainty_hz"),
        "tail_beat_frequency_zero_crossing_hz": weighted("frequency_zero_crossing_hz"),
        "undulation_angle_deg": weighted("undulation_angle_deg"),
        "undulation_angle_sem_deg": combined("undulation_angle_sem_deg"),
        "tail_amplitude_px": weighted("tail_amplitude_px"),
        "tail_amplitude_sem_px": combined("tail_amplitude_sem_px"),
        "body_wavelength_px": None if wavelength is None else wavelength * length_px,
        "body_wave_speed_px_s": None if wavelength is None or frequency is None else wavelength * length_px * frequency,
    }


def _bout_entry(bout: Bout, times, centroids, valid, head_fixed: bool) -> dict:
    c = bout.cycles
    span = slice(bout.first, bout.last)
    entry = {"start_s": float(times[bout.first]), "end_s": float(times[bout.last - 1]),
             "duration_s": float(times[bout.last - 1] - times[bout.first]), "frames": bout.last - bout.first,
             "cycles": 0 if c is None else c.cycles, "counted": bout.counted,
             "tail_beat_frequency_hz": None if c is None else c.frequency_spectral_hz,
             "tail_beat_frequency_zero_crossing_hz": None if c is None else c.frequency_zero_crossing_hz,
             "undulation_angle_deg": None if c is None else c.undulation_angle_deg,
             "tail_amplitude_px": None if c is None else c.tail_amplitude_px}
    if not head_fixed:
        entry["swimming_speed_px_s"] = swimming_speed(times[span], np.array([centroids[i] for i in valid[span]]))[0]
    return entry


def _to_metres(record: dict, scale: float) -> None:
    """Adds the metre twin of every *_px and *_px_s value [m, m/s] of `record`."""
    for key in [k for k in record if k.endswith(("_px", "_px_s")) and k not in ("frame_size_px", "roi_px")]:
        value = record[key]
        record[key.replace("_px", "_m")] = (None if value is None else [v / scale for v in value]
                                            if isinstance(value, list) else value / scale)


def _limits(bouts: list[Bout], frequency: float | None, fps: float, frames: int, length_px: float) -> list[str]:
    """Why the video gives no headline figures (empty if it does)."""
    limits = []
    if length_px < MIN_LENGTH_PX:
        limits.append(f"the fish's midline is {length_px:.0f} px long: below the {MIN_LENGTH_PX:.0f} px the analysis "
                      "was shown to measure (docs/video.md); film it closer or at a higher resolution")
    if not any(b.counted for b in bouts):
        most = max(0 if b.cycles is None else b.cycles.cycles for b in bouts)
        where = f"{frames} frames ({frames / fps:.2f} s)" if len(bouts) == 1 else f"any of its {len(bouts)} bouts"
        limits.append(f"only {most} whole tail-beat cycle{'s' if most != 1 else ''} in {where}: "
                      f"at least {MIN_CYCLES} are needed")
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
    write_file(path, lambda tmp: pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.4f"))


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
             f"# the undulation angle measured from {report['settings']['pivot_fraction']:.3f} of the length "
             f"({report['settings']['tail']} tail)",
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
    write_file(path, lambda tmp: tmp.write_text("\n".join(lines) + "\n"))
    return path
