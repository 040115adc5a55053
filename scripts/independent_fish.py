"""An independent synthetic test set for `orchestrator analyze-video` (issue 36):
`python scripts/independent_fish.py [--set development|acceptance|second|third|fourth|fifth] [--only NAME]`.

A second generator that shares no code and no drawing rule with orchestrator/video
(render.py, synthetic.py): the body is an elliptical rigid hull joined to a tapering
tail, the tail's lateral excursion (not its angle) is prescribed and grows as a power
law of the distance from its root, the caudal fin is a rigid plate along the
peduncle's tangent (lunate, emarginate, square or pointed, translucent), the fish
swims a slowly curving path with whole-body recoil (yaw and sway), and the camera is a
camcorder's: exposure blur over half a frame, defocus, sensor noise, a lighting drift
and a moving vignette, JPEG or MPEG-4 compression.

Kinematics (body frame: x forward, the snout at 0, u the distance back along the hull's
axis [px]): y(u, t) = A(t) ((u - bL) / (L - bL))^p sin(2 pi f t - 2 pi k (u - bL) /
(L - bL)) behind the bending point bL up to the peduncle (1 - FIN) L, zero in front;
A(t) ramps up and down over `ramp` beats at a bout's ends (raised cosine).

Truth, on the analyser's definitions (docs/video.md): the bending point is the arc
length along the drawn centre line to bL over the arc length to the tail tip (the
middle of the fin's trailing edge: a notch's apex, a point's tip), the mean over the
frames; the undulation angle is the peak-to-peak over a beat of the angle from the
bending point to the tail tip against the hull's backward axis, the mean over the
beats at full amplitude (sampled at 4 kHz); the frequency per bout as drawn.

Draws: `development` (seed 36001), on which changes to the analyser are tried;
`acceptance` (seed 36002, other parameters) and `second` (36003), each drawn and measured
before anything was tried on it, then looked at and so joined to the chosen-on set, as
were `third` (36004) and `fourth` (36005), held out and looked at since; and `fifth`
(36006), held out (docs/video.md keeps them apart). Clip k of a draw has the seed 100
seed + k. Writes only into a temporary folder.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

FIN = 0.16            # the caudal fin's share of the length
FINS = ("lunate", "emarginate", "square", "pointed")
TRUTH_RATE = 4000.0   # samples a second of the truth [1/s]
EXPOSURE = 0.5        # of a frame period: the shutter is open this long (motion blur)
SUBFRAMES = 4         # exposures averaged over it
FINE = 8              # points a pixel along each axis where a polygon's cover is sampled


@dataclass(frozen=True)
class Fish:
    """One clip: the fish, its swimming and the camera (lengths px, angles deg, times s)."""
    length: float = 120.0          # L: snout to the fin's trailing edge along the hull's axis
    bend: float = 0.55             # b: the tail bends behind this fraction of L
    power: float = 2.0             # p: the excursion's growth law behind bL
    excursion: float = 0.18        # A: the peduncle's excursion [fraction of L]
    waves: float = 0.4             # k: phase lag over the tail [cycles]
    hull_width: float = 0.22       # of L, the hull's largest width
    fin: str = "lunate"            # lunate | emarginate | square | pointed
    fin_opacity: float = 0.7
    bouts: tuple[tuple[float, float, float], ...] = ((0.0, 4.0, 1.3),)   # (start, end, frequency [Hz])
    ramp: float = 0.75             # beats over which a bout's amplitude ramps at each end
    duration: float = 4.0
    head_fixed: bool = False
    speed: float = 0.35            # body lengths a second, in bouts
    curvature: float = 0.15        # the path's turning [rad/s], varying slowly
    recoil_yaw: float = 3.0        # deg, the hull's yaw against the tail
    recoil_sway: float = 0.01      # of L, the hull's sideways sway
    fps: float = 30.0
    size: tuple[int, int] = (640, 480)
    contrast: float = 0.45         # how much darker than the bottom the fish is
    noise: float = 3.0             # grey levels (of 255)
    defocus: float = 0.8           # px, Gaussian sigma
    drift: float = 0.12            # lighting drift, fraction of the grey level
    codec: str = "jpeg"            # jpeg (images, quality 80) | mp4 (a video file)
    seed: int = 0


def amplitude(fish: Fish, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A(t)/A in [0, 1] and the phase 2 pi f t accumulated per bout [rad]."""
    level, phase = np.zeros_like(t), np.zeros_like(t)
    for start, end, f in fish.bouts:
        ramp = fish.ramp / f
        up = np.clip((t - start) / ramp, 0, 1) if start > 0 else np.ones_like(t)
        down = np.clip((end - t) / ramp, 0, 1) if end < fish.duration else np.ones_like(t)
        inside = (t >= start) & (t <= end)
        level[inside] = (0.5 - 0.5 * np.cos(np.pi * np.minimum(up, down)))[inside]
        phase[inside] = 2 * math.pi * f * (t[inside] - start)
    return level, phase


def centre_line(fish: Fish, level: float, phase: float, n: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 2) body frame [px] from the snout to the peduncle, the peduncle's unit
    tangent backwards): x = -u, y the prescribed excursion."""
    L, root = fish.length, fish.bend * fish.length
    peduncle = (1 - FIN) * L
    u = np.union1d(np.linspace(0, peduncle, n), [root])
    xi = np.clip((u - root) / (L - root), 0, None)
    a = fish.excursion * L * level
    y = a * xi ** fish.power * np.sin(phase - 2 * math.pi * fish.waves * xi)
    dxi = 1e-4
    xe = (peduncle - root) / (L - root)
    slope = a * ((xe ** fish.power * np.sin(phase - 2 * math.pi * fish.waves * xe))
                 - ((xe - dxi) ** fish.power * np.sin(phase - 2 * math.pi * fish.waves * (xe - dxi)))) / dxi / (L - root)
    tangent = np.array([-1.0, slope]) / math.hypot(1.0, slope)
    return np.column_stack([-u, y]), tangent


def body_outline(fish: Fish, points: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(hull and tail polygon, fin polygon, tail tip) in the body frame [px]. The hull's
    half width is an ellipse over the front 0-0.6 L (widest at 0.3 L); the tail tapers
    linearly to 0.04 L at the peduncle; the fin is a rigid plate of FIN L along the
    peduncle's tangent."""
    L = fish.length
    u = -points[:, 0]
    w = 0.5 * fish.hull_width * L
    ellipse = w * np.sqrt(np.clip(1 - ((u - 0.3 * L) / (0.3 * L)) ** 2, 0, 1))
    taper = np.interp(u, [0.45 * L, (1 - FIN) * L], [w * math.sqrt(1 - 0.25), 0.04 * L])
    half = np.where(u < 0.45 * L, ellipse, taper)
    d = np.gradient(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.column_stack([-d[:, 1], d[:, 0]])
    body = np.vstack([points + half[:, None] * normal, (points - half[:, None] * normal)[::-1]])
    root, side = points[-1], np.array([-tangent[1], tangent[0]])
    c, span = FIN * L, 0.28 * L * 0.5
    if fish.fin == "lunate":          # a crescent: the notch's apex 45 % of the way back
        rim = [(0.1, 0.3), (0.75, 1.0), (1.0, 1.05), (0.7, 0.4), (0.55, 0.0), (0.7, -0.4), (1.0, -1.05),
               (0.75, -1.0), (0.1, -0.3)]
        tip = 0.55
    elif fish.fin == "emarginate":    # a shallow notch
        rim = [(0.0, 0.3), (0.9, 0.9), (1.0, 0.85), (0.88, 0.0), (1.0, -0.85), (0.9, -0.9), (0.0, -0.3)]
        tip = 0.88
    elif fish.fin == "square":
        rim = [(0.0, 0.3), (0.95, 0.7), (1.0, 0.7), (1.0, -0.7), (0.95, -0.7), (0.0, -0.3)]
        tip = 1.0
    elif fish.fin == "pointed":       # lanceolate
        rim = [(0.0, 0.35), (0.4, 0.45), (1.0, 0.0), (0.4, -0.45), (0.0, -0.35)]
        tip = 1.0
    else:
        raise ValueError(f"fin must be lunate, emarginate, square or pointed, got {fish.fin!r}")
    fin = np.array([root + tangent * c * a + side * span * b for a, b in rim])
    return body, fin, root + tangent * c * tip


def path(fish: Fish, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image position [px] of the hull's 0.25 L point and the heading [rad, image x right,
    y down] at times t: a slowly weaving path (the curvature a slow sine), recoil on top."""
    level, phase = amplitude(fish, t)
    h0 = 0.4
    centre = np.array(fish.size, dtype=float) / 2
    if fish.head_fixed:
        return np.tile(centre, (len(t), 1)), np.full_like(t, h0)
    heading = h0 + fish.curvature * fish.duration / (2 * math.pi) * np.sin(2 * math.pi * t / fish.duration)
    dt = np.diff(t, prepend=t[0])
    v = fish.speed * fish.length * (0.3 + 0.7 * level)
    step = np.column_stack([np.cos(heading), np.sin(heading)]) * (v * dt)[:, None]
    position = np.cumsum(step, axis=0)
    position += centre - 0.5 * (position[0] + position[-1])
    yaw = math.radians(fish.recoil_yaw) * level * np.sin(phase + math.pi)
    sway = fish.recoil_sway * fish.length * level * np.sin(phase + 0.5 * math.pi)
    normal = np.column_stack([-np.sin(heading), np.cos(heading)])
    return position + sway[:, None] * normal, heading + yaw


def to_image(points: np.ndarray, position: np.ndarray, heading: float, L: float) -> np.ndarray:
    """Body-frame points (x forward, y left) placed with the 0.25 L point at `position`."""
    rel = points + np.array([0.25 * L, 0.0])
    c, s = math.cos(heading), math.sin(heading)
    return np.column_stack([position[0] + rel[:, 0] * c + rel[:, 1] * s,
                            position[1] + rel[:, 0] * s - rel[:, 1] * c])


def truth(fish: Fish) -> dict:
    """The clip's truth (module docstring): per bout the frequency, overall the
    beat-weighted frequency and undulation angle [deg] and the bending point [of the length]."""
    t = np.arange(int(fish.duration * TRUTH_RATE)) / TRUTH_RATE
    level, phase = amplitude(fish, t)
    angle, fractions = np.empty_like(t), []
    for k in range(len(t)):
        points, tangent = centre_line(fish, level[k], phase[k], 60)
        _, _, tip = body_outline(fish, points, tangent)
        pivot = np.array([-fish.bend * fish.length, 0.0])
        rel = tip - pivot
        angle[k] = math.atan2(rel[1], -rel[0])
        if k % 40 == 0:
            arc = np.sum(np.linalg.norm(np.diff(np.vstack([points, tip]), axis=0), axis=1))
            fractions.append(fish.bend * fish.length / arc)
    sweeps, frequencies = [], []
    for start, end, f in fish.bouts:
        period = 1.0 / f
        beat = start + fish.ramp * period if start > 0 else start          # a bout ramps only inside the clip
        last = end - fish.ramp * period if end < fish.duration else end
        while beat + period <= last + 1e-9:
            inside = (t >= beat) & (t < beat + period)
            sweeps.append(float(np.ptp(angle[inside])))
            frequencies.append(f)
            beat += period
    return {"frequency_hz": float(np.mean(frequencies)), "bout_frequencies_hz": [f for _, _, f in fish.bouts],
            "undulation_angle_deg": math.degrees(float(np.mean(sweeps))),
            "bending_point_fraction": float(np.mean(fractions)), "fps": fish.fps}


def coverage(polygon: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The fraction of each pixel of a (rows, cols) image inside `polygon` ((k, 2) image x,
    y [px], pixel centres at integers): filled at FINE x FINE points a pixel in its
    bounding box and averaged. OpenCV's anti-aliased fill grows a shape by 0.7 px all
    round (a 30 px square covers 31.4), which put every drawn outline, the tail tip with
    it, that far outside the geometry the truth is taken from."""
    h, w = shape
    x0, y0 = (max(0, int(np.floor(polygon[:, k].min())) - 1) for k in (0, 1))
    x1, y1 = min(w, int(np.ceil(polygon[:, 0].max())) + 2), min(h, int(np.ceil(polygon[:, 1].max())) + 2)
    out = np.zeros(shape, np.float32)
    if x1 <= x0 or y1 <= y0:
        return out
    fine = np.zeros(((y1 - y0) * FINE, (x1 - x0) * FINE), np.uint8)
    points = (polygon - [x0, y0] + 0.5) * FINE - 0.5          # a fine point's centre at each integer
    cv2.fillPoly(fine, [np.round(points * 16).astype(np.int32)], 1, cv2.LINE_8, shift=4)
    out[y0:y1, x0:x1] = fine.reshape(y1 - y0, FINE, x1 - x0, FINE).mean(axis=(1, 3))
    return out


def exposures(fish: Fish) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(level, phase, position, heading) at each frame's SUBFRAMES exposures, (frames x
    SUBFRAMES) of them in order: what `draw` draws each frame from."""
    frames = int(round(fish.duration * fish.fps))
    offsets = (np.arange(SUBFRAMES) + 0.5) / SUBFRAMES * EXPOSURE / fish.fps
    times = ((np.arange(frames) / fish.fps)[:, None] + offsets[None, :]).ravel()
    return (*amplitude(fish, times), *path(fish, times))


def drawn_tips(fish: Fish) -> np.ndarray:
    """(frames, 2) image x, y [px] of the tail tip (the truth's: the middle of the fin's
    trailing edge) in each frame, the mean over its exposures."""
    level, phase, position, heading = exposures(fish)
    tips = []
    for k in range(len(level)):
        points, tangent = centre_line(fish, level[k], phase[k])
        tips.append(to_image(body_outline(fish, points, tangent)[2][None], position[k], heading[k], fish.length)[0])
    return np.array(tips).reshape(-1, SUBFRAMES, 2).mean(axis=1)


def draw(fish: Fish, folder: Path) -> str:
    """Write the clip into `folder` (JPEG frames, or clip.mp4); the source to analyse."""
    rng = np.random.default_rng(fish.seed)
    w, h = fish.size
    grid = rng.normal(0, 1, (h // 40 + 2, w // 40 + 2)).astype(np.float32)
    texture = cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    bottom = 150 + 10 * texture + 25 * (xx / w - 0.5)
    frames = int(round(fish.duration * fish.fps))
    level, phase, position, heading = exposures(fish)
    folder.mkdir(parents=True, exist_ok=True)
    writer = None
    if fish.codec == "mp4":
        writer = cv2.VideoWriter(str(folder / "clip.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), fish.fps, (w, h), False)
    for i in range(frames):
        cover = np.zeros((h, w), np.float32)
        for j in range(SUBFRAMES):
            k = i * SUBFRAMES + j
            points, tangent = centre_line(fish, level[k], phase[k])
            body, fin, _ = body_outline(fish, points, tangent)
            body_cover, fin_cover = (coverage(to_image(polygon, position[k], heading[k], fish.length), (h, w))
                                     for polygon in (body, fin))
            cover += np.maximum(body_cover, fin_cover * fish.fin_opacity) / SUBFRAMES
        t = i / fish.fps
        light = 1 + fish.drift * math.sin(2 * math.pi * t / max(fish.duration, 1.0))
        cx = w * (0.5 + 0.3 * math.sin(2 * math.pi * 0.7 * t / max(fish.duration, 1.0)))
        vignette = 1 - 0.15 * ((xx - cx) ** 2 + (yy - h / 2) ** 2) / (w * w / 4)
        image = bottom * (1 - fish.contrast * cover) * light * vignette
        if fish.defocus > 0:
            image = cv2.GaussianBlur(image, (0, 0), fish.defocus)
        image = np.clip(image + rng.normal(0, fish.noise, image.shape), 0, 255).astype(np.uint8)
        if writer is not None:
            writer.write(image)
        else:
            cv2.imwrite(str(folder / f"frame_{i:05d}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 80])
    if writer is not None:
        writer.release()
        return str(folder / "clip.mp4")
    return str(folder)


def _set(seed: int, specs: dict) -> dict[str, Fish]:
    """The clips of one draw, each with its own noise and bottom (seeds 100 seed + k)."""
    return {name: replace(fish, seed=100 * seed + k) for k, (name, fish) in enumerate(specs.items())}


# The development draw: changes to the analyser are tried on these.
DEVELOPMENT = _set(36001, {
    "carp 55 %, p 2, lunate, 30 fps, 1.3 Hz": Fish(bend=0.55, power=2, excursion=0.30, fin="lunate",
                                                   bouts=((0, 5, 1.3),), duration=5, fps=30),
    "carp 55 %, p 2, lunate, 30 fps, 0.8 Hz": Fish(bend=0.55, power=2, excursion=0.40, fin="lunate",
                                                   bouts=((0, 6, 0.8),), duration=6, fps=30),
    "stiff 65 %, p 2.5, square, 25 fps, 1.1 Hz": Fish(bend=0.65, power=2.5, excursion=0.26, fin="square",
                                                      bouts=((0, 5, 1.1),), duration=5, fps=25, codec="mp4"),
    "stiff 72 %, p 1.5, emarginate, 50 fps, 2 bouts": Fish(bend=0.72, power=1.5, excursion=0.16, fin="emarginate",
                                                          bouts=((0.4, 2.2, 2.0), (3.0, 4.6, 2.4)), duration=5,
                                                          fps=50, length=140),
    "flexible 40 %, p 1.3, pointed, 100 fps, head-fixed": Fish(bend=0.4, power=1.3, excursion=0.3, fin="pointed",
                                                             bouts=((0.3, 1.3, 6.0), (1.8, 2.8, 7.0)), duration=3,
                                                             fps=100, head_fixed=True, hull_width=0.15),
    "larva 36 %, p 1.2, pointed, 500 fps, 2 bouts": Fish(bend=0.36, power=1.2, excursion=0.35, fin="pointed",
                                                       bouts=((0.0, 0.3, 24.0), (0.6, 0.9, 27.0)), duration=1.1,
                                                       fps=500, length=70, hull_width=0.14, size=(400, 300),
                                                       speed=2.0, curvature=0.5),
})

# The acceptance draw: held out, drawn and measured before any change to the analyser.
ACCEPTANCE = _set(36002, {
    "carp 55 %, p 2, lunate, 30 fps, 1.3 Hz": Fish(bend=0.55, power=2, excursion=0.30, fin="lunate",
                                                   bouts=((0, 5, 1.3),), duration=5, fps=30, length=130),
    "carp 55 %, p 2, lunate, 30 fps, 0.8 Hz": Fish(bend=0.55, power=2, excursion=0.42, fin="lunate",
                                                   bouts=((0, 7, 0.8),), duration=7, fps=30, length=110),
    "carp 60 %, p 2.2, emarginate, 25 fps, mp4": Fish(bend=0.6, power=2.2, excursion=0.28, fin="emarginate",
                                                      bouts=((0, 6, 1.0),), duration=6, fps=25, codec="mp4"),
    "stiff 70 %, p 2, square, 30 fps, 2 bouts": Fish(bend=0.7, power=2, excursion=0.2, fin="square",
                                                     bouts=((0.5, 2.8, 1.6), (3.6, 5.8, 1.9)), duration=6.3,
                                                     fps=30, length=150),
    "stiff 75 %, p 1.6, lunate, 60 fps": Fish(bend=0.75, power=1.6, excursion=0.15, fin="lunate",
                                              bouts=((0, 4, 2.2),), duration=4, fps=60, length=140),
    "stiff 65 %, p 3, pointed, 25 fps, slow turn": Fish(bend=0.65, power=3, excursion=0.3, fin="pointed",
                                                        bouts=((0, 6, 0.9),), duration=6, fps=25, curvature=0.3),
    "medium 50 %, p 1.8, square, 50 fps, head-fixed": Fish(bend=0.5, power=1.8, excursion=0.28, fin="square",
                                                           bouts=((0.3, 1.9, 3.0), (2.6, 4.2, 3.4)), duration=4.5,
                                                           fps=50, head_fixed=True),
    "medium 45 %, p 1.5, emarginate, 120 fps": Fish(bend=0.45, power=1.5, excursion=0.25, fin="emarginate",
                                                    bouts=((0, 2.5, 5.0),), duration=2.5, fps=120, length=100,
                                                    hull_width=0.17),
    "flexible 38 %, p 1.3, pointed, 200 fps, head-fixed": Fish(bend=0.38, power=1.3, excursion=0.3, fin="pointed",
                                                             bouts=((0.2, 0.7, 20.0), (1.0, 1.5, 23.0)),
                                                             duration=1.7, fps=200, head_fixed=True,
                                                             hull_width=0.14, length=90, size=(320, 240)),
    "larva 35 %, p 1.2, pointed, 500 fps": Fish(bend=0.35, power=1.2, excursion=0.32, fin="pointed",
                                               bouts=((0.1, 0.45, 26.0), (0.7, 1.0, 30.0)), duration=1.1, fps=500,
                                               length=75, hull_width=0.13, size=(400, 300), speed=2.0,
                                               curvature=0.6),
    "flexible 42 %, p 1.4, lunate, 250 fps": Fish(bend=0.42, power=1.4, excursion=0.28, fin="lunate",
                                                 bouts=((0.0, 1.2, 9.0),), duration=1.2, fps=250, length=90,
                                                 size=(360, 280), speed=1.5),
    "stiff 60 %, p 2, lunate, 30 fps, 80 px": Fish(bend=0.6, power=2, excursion=0.3, fin="lunate",
                                                   bouts=((0, 6, 1.5),), duration=6, fps=30, length=80,
                                                   noise=4, drift=0.2),
})


def drawn_set(seed: int, count: int = 12, dealt: bool = False) -> dict[str, Fish]:
    """A draw whose every parameter comes from `seed` by rules fixed before it was run
    (issue 36, docs/video.md's second held-out draw): clip k's bending point b in the k-th
    of `count` equal strata of 35-75 % (the first at 35 %, the last at 75 %); the body from
    b: flexible below 45 % (p 1.1-1.6, hull 0.12-0.16 L wide, 65-110 px, 100-500 fps, 5-30
    Hz), stiff from 60 % (p 1.6-3, hull 0.18-0.24, 80-150 px, 25-60 fps, 0.7-2.5 Hz),
    medium between (p 1.4-2.4, hull 0.15-0.22, 80-150 px, 30-120 fps, 1.5-6 Hz), the
    frequency at most an eighth of the frame rate; the first clip at 500 fps, the last at
    25; excursion 0.15-0.4 L, waves 0.2-0.6, any of the four fins (opacity 0.6-0.9); two
    bouts with probability 0.4 (the second 1-1.25 times as fast, 2 beats apart), else one
    over the whole clip, 4-8 beats a bout; head-fixed with probability 0.25, MPEG-4 with
    0.3; noise 2-5 grey levels, defocus 0.5-1.2 px, lighting drift 5-20 %, path
    curvature 0.05-0.4 rad/s, recoil yaw 1-4 deg; 640x480 px up to 60 fps, 400x300 above,
    the path's travel at most half the frame's width. Uniform draws throughout. `dealt`
    (the third draw) deals the fins, head-fixed clips and MPEG-4 files instead of drawing
    each clip's: the four fins from a shuffled deck holding each equally often (three in
    four with a trailing edge), head-fixed on a quarter of the clips and MPEG-4 on 30 %
    (rounded), those clips a uniform choice."""
    rng = np.random.default_rng(seed)
    bends = 0.35 + 0.40 * (np.arange(count) + rng.uniform(0, 1, count)) / count
    bends[0], bends[-1] = 0.35, 0.75
    if dealt:
        fins = [str(f) for f in rng.permutation(np.resize(FINS, count))]
        fixed = set(rng.choice(count, count // 4, replace=False).tolist())
        mpeg = set(rng.choice(count, round(0.3 * count), replace=False).tolist())
    fishes = {}
    for k, bend in enumerate(bends):
        if bend < 0.45:
            kind, power, width, length, rates, band = "flexible", (1.1, 1.6), (0.12, 0.16), (65, 110), \
                (100, 200, 250, 500), (5.0, 30.0)
        elif bend >= 0.6:
            kind, power, width, length, rates, band = "stiff", (1.6, 3.0), (0.18, 0.24), (80, 150), \
                (25, 30, 50, 60), (0.7, 2.5)
        else:
            kind, power, width, length, rates, band = "medium", (1.4, 2.4), (0.15, 0.22), (80, 150), \
                (30, 50, 60, 100, 120), (1.5, 6.0)
        fps = 500.0 if k == 0 else 25.0 if k == count - 1 else float(rng.choice(rates))
        frequency = float(rng.uniform(band[0], min(band[1], fps / 8)))
        beats = int(rng.integers(4, 9))
        if rng.uniform() < 0.4:
            second = frequency * float(rng.uniform(1.0, 1.25))
            start = float(rng.uniform(0.0, 1.0)) / frequency
            end = start + beats / frequency
            later = end + 2 / frequency
            bouts = ((start, end, frequency), (later, later + beats / second, second))
            duration = bouts[1][1] + float(rng.uniform(0.0, 1.0)) / frequency
        else:
            duration = beats / frequency
            bouts = ((0.0, duration, frequency),)
        size = (640, 480) if fps <= 60 else (400, 300)
        fish_length = float(rng.uniform(*length))
        speed = min(float(rng.uniform(0.2, 1.5)), 0.5 * size[0] / (fish_length * duration))
        fin = fins[k] if dealt else str(rng.choice(FINS))
        head_fixed = k in fixed if dealt else bool(rng.uniform() < 0.25)
        fishes[f"{kind} {100 * bend:.0f} %, {fin}, {fps:g} fps, {len(bouts)} bout(s)"
               f"{', head-fixed' if head_fixed else ''}"] = Fish(
            length=fish_length, bend=float(bend), power=float(rng.uniform(*power)),
            excursion=float(rng.uniform(0.15, 0.4)), waves=float(rng.uniform(0.2, 0.6)),
            hull_width=float(rng.uniform(*width)), fin=fin, fin_opacity=float(rng.uniform(0.6, 0.9)),
            bouts=bouts, duration=duration, head_fixed=head_fixed, speed=speed,
            curvature=float(rng.uniform(0.05, 0.4)), recoil_yaw=float(rng.uniform(1.0, 4.0)), fps=fps, size=size,
            noise=float(rng.uniform(2.0, 5.0)), defocus=float(rng.uniform(0.5, 1.2)),
            drift=float(rng.uniform(0.05, 0.2)),
            codec="mp4" if (k in mpeg if dealt else rng.uniform() < 0.3) else "jpeg")
    return _set(seed, fishes)


# The second held-out draw (issue 36): its rules and seed written down and committed before it
# was drawn or run, nothing chosen on it when it was run; since looked at, it is chosen on.
SECOND = drawn_set(36003)
# The third held-out draw (issue 36, session 6): 16 clips by drawn_set's rules, the fins,
# head-fixed clips and MPEG-4 files dealt; written down and committed before it was drawn or run.
THIRD = drawn_set(36004, count=16, dealt=True)
# The fourth held-out draw (issue 36, session 7): 16 more clips by the third's rules, another seed;
# written down and committed before it was drawn or run, after the third had been looked at.
FOURTH = drawn_set(36005, count=16, dealt=True)
# The fifth held-out draw (issue 36, session 7): by the same rules, another seed; written down and
# committed before it was drawn or run, after the fourth had been looked at (segment.repair).
FIFTH = drawn_set(36006, count=16, dealt=True)
SETS = {"development": DEVELOPMENT, "acceptance": ACCEPTANCE, "second": SECOND, "third": THIRD, "fourth": FOURTH,
        "fifth": FIFTH}


def measure(name: str, fish: Fish, work: Path) -> dict:
    """Draw and analyse one clip: its truth beside the analyser's figures."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from orchestrator.video.analyze import analyze
    source = draw(fish, work / "clip")
    start = time.perf_counter()
    report = analyze(source, work / "analysis", fps=fish.fps)
    figures = report if report["reliable"] else report["unreliable_estimates"]
    return {"name": name, "truth": truth(fish), "seconds": time.perf_counter() - start,
            "frequency_hz": figures["tail_beat_frequency_hz"],
            "bout_frequencies_hz": [b["tail_beat_frequency_hz"] for b in report["bouts"]],
            "bending_point_fraction": report["bending_point_fraction"],
            "undulation_angle_deg": figures["undulation_angle_deg"],
            "frames_without_fish": report["frames_without_fish"]}


def main(argv=None) -> int:
    import tempfile
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=sorted(SETS), default="acceptance")
    parser.add_argument("--only", help="one clip's name")
    parser.add_argument("--json", type=Path, help="also write the rows here")
    args = parser.parse_args(argv)
    rows = []
    print("| clip | f true | measured [Hz] | bending point true | measured | angle true [deg] | measured (error) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, fish in SETS[args.set].items():
        if args.only and args.only != name:
            continue
        with tempfile.TemporaryDirectory(prefix="robofish_independent_") as tmp:
            row = measure(name, fish, Path(tmp))
        rows.append(row)
        t = row["truth"]
        print(f"| {name} | {t['frequency_hz']:.3g} | {row['frequency_hz']:.3f} "
              f"({', '.join(f'{f:.3g}' for f in row['bout_frequencies_hz'] if f)}) | "
              f"{t['bending_point_fraction']:.3f} | {row['bending_point_fraction']:.3f} | "
              f"{t['undulation_angle_deg']:.1f} | {row['undulation_angle_deg']:.1f} "
              f"({row['undulation_angle_deg'] - t['undulation_angle_deg']:+.1f}) |", flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
