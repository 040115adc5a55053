"""Synthetic footage of a fish of any proportions, for testing the video analysis on
what the project's own robot is not: a body that bends from `tail_start` of its length
(a live fish has no joint at 2/3), forked, rounded or truncate caudal fins, larva-sized
to carp-sized fish, swim bouts between glides and still periods, head-fixed
preparations, any frame rate. The truth (frequency, the undulation angle on the
project's definition, bouts, the bending point) comes from the geometry at 2 kHz, not
from the images.

Kinematics (body frame, x forward, the snout at the origin, s the arc length from it):
rigid in front of s = tail_start L; behind it the local angle of the centre line is
phi(xi, t) = a(t) xi sin(2 pi f t - 2 pi wave xi), xi in [0, 1] over the tail up to
the fin, which is rigid and continues the last angle. a(t) is switched on and off by
raised-cosine ramps of a quarter beat at each bout's ends. A free swimmer recoils (the
whole body yaws about 0.3 L, against the tail) and glides at a speed that decays with
a time constant `glide_tau` between bouts; a head-fixed one stays put.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import detrend

from .kinematics import peak_to_peak, upward_crossings
from .render import SUPERSAMPLE, Look, bottom_image, cover, shade

TRUTH_RATE = 2000.0     # samples per second of the truth signals [1/s]
FIN = 0.14              # the caudal fin's share of the length [1]


@dataclass(frozen=True)
class Swimmer:
    """A synthetic fish and how it swims (lengths in px, angles in deg, times in s)."""
    length: float = 100.0                  # snout to the fin's trailing edge on the centre line
    tail_start: float = 0.6                # where the body starts to bend [fraction of the length]
    width: float = 0.16                    # largest body width [fraction of the length]
    fin: str = "forked"                    # forked | rounded | truncate
    frequency: float = 3.0                 # tail-beat frequency [Hz]
    amplitude: float = 50.0                # a: the bend at the fin's root [deg]
    wave: float = 0.4                      # body waves along the tail [1]
    bouts: tuple[tuple[float, float], ...] | None = None   # (start, end) [s]; None: swims throughout
    duration: float = 4.0
    head_fixed: bool = False
    speed: float = 1.0                     # swimming speed in bouts [lengths/s]
    glide_tau: float = 0.4                 # speed decay between bouts [s]
    recoil: float = 4.0                    # head yaw amplitude [deg] (free swimmers)
    heading: float = 20.0                  # direction of swimming in the image [deg, 0 = right, + = up]
    look: Look = field(default_factory=Look)


def _bout_times(fish: Swimmer) -> tuple[tuple[float, float], ...]:
    return fish.bouts if fish.bouts is not None else ((0.0, fish.duration),)


def envelope(fish: Swimmer, t: np.ndarray) -> np.ndarray:
    """a(t) / a: 1 inside the bouts, 0 outside, raised-cosine ramps of a quarter beat."""
    ramp = 0.25 / fish.frequency
    out = np.zeros_like(t)
    for start, end in _bout_times(fish):
        rise = np.clip((t - start) / ramp, 0, 1) if start > 0 else np.ones_like(t)
        fall = np.clip((end - t) / ramp, 0, 1) if end < fish.duration else np.ones_like(t)
        inside = (t >= start) & (t <= end)
        out[inside] = np.maximum(out[inside], (0.5 - 0.5 * np.cos(np.pi * rise * fall))[inside])
    return out


def centre_line(fish: Swimmer, t: float, n: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """Arc lengths s [px] and points (n + 2, 2) of the centre line in the body frame (x
    forward, snout at 0), from the snout to the fin's trailing edge; the bending point
    and the fin's root are points of it, so that the fin's part is straight."""
    start, fin_root = fish.tail_start * fish.length, (1 - FIN) * fish.length
    s = np.union1d(np.linspace(0.0, fish.length, n), [start, fin_root])
    xi = np.clip((s - start) / (fin_root - start), 0.0, 1.0)
    a = math.radians(fish.amplitude) * float(envelope(fish, np.array([t]))[0])
    phi = np.where(s > start, a * xi * np.sin(2 * math.pi * (fish.frequency * t - fish.wave * xi)), 0.0)
    ds = np.diff(s)
    mid = 0.5 * (phi[1:] + phi[:-1])
    x = -np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))])
    y = np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))])
    return s, np.column_stack([x, y])


def tip_arc(fish: Swimmer) -> float:
    """Arc length [px] of the tail tip, the centre line's last point on the fish: the
    fin's trailing edge, or the fork of a forked fin (its lobes reach further, off the
    centre line)."""
    return fish.length * (1 - 0.6 * FIN) if fish.fin == "forked" else fish.length


def tail_angle(fish: Swimmer, t: float) -> float:
    """The tail angle [rad]: from the bending point to the tail tip, against the rigid
    front's backward axis (the project's definition, robofish.tail)."""
    s, points = centre_line(fish, t)
    pivot, tip = (np.array([np.interp(arc, s, points[:, k]) for k in (0, 1)])
                  for arc in (fish.tail_start * fish.length, tip_arc(fish)))
    rel = tip - pivot
    return math.atan2(rel[1], -rel[0])


def half_width(fish: Swimmer, s: np.ndarray) -> np.ndarray:
    """Half the body width [px] along the centre line: an elliptic snout to the widest
    point at 0.2 L, tapering to an eighth of that at the fin's root; the fin's own
    outline is drawn separately."""
    sigma = s / fish.length
    widest = 0.5 * fish.width * fish.length
    nose = widest * np.sqrt(np.clip(1 - (1 - sigma / 0.2) ** 2, 0, 1))
    body = widest * np.interp(sigma, [0.2, 1 - FIN], [1.0, 0.125])
    return np.where(sigma < 0.2, nose, body)


def outline(fish: Swimmer, t: float) -> np.ndarray:
    """The fish's outline (m, 2) in the body frame [px]: both flanks and the fin."""
    s, points = centre_line(fish, t)
    tangent = np.gradient(points, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    body = s <= (1 - FIN) * fish.length
    h = half_width(fish, s)[body]
    left, right = points[body] + h[:, None] * normal[body], points[body] - h[:, None] * normal[body]
    root = points[body][-1]                     # the fin continues the centre line's last angle
    axis = (points[-1] - root) / np.linalg.norm(points[-1] - root)
    side = np.array([-axis[1], axis[0]])
    fin_length, span = FIN * fish.length, 0.5 * fish.width * fish.length * 1.1
    if fish.fin == "forked":       # two lobes, the fork's notch at 40 % of the fin's length
        edge = [root + axis * fin_length + side * span, root + axis * 0.4 * fin_length,
                root + axis * fin_length - side * span]
    elif fish.fin == "rounded":
        angles = np.linspace(math.pi / 2, -math.pi / 2, 9)
        edge = [root + axis * (0.7 * fin_length + 0.3 * fin_length * math.cos(a)) + side * span * math.sin(a)
                for a in angles]
    elif fish.fin == "truncate":
        edge = [root + axis * fin_length + side * span, root + axis * fin_length - side * span]
    else:
        raise ValueError(f"fin must be forked, rounded or truncate, got {fish.fin!r}")
    return np.vstack([left, np.array(edge), right[::-1]])


def pose(fish: Swimmer, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image position [px] of the body-frame origin (the snout) and the heading [rad]
    (0 = right, + = up) at times t: gliding between bouts, recoiling in them."""
    look = fish.look
    heading0 = math.radians(fish.heading)
    yaw = np.zeros_like(t)
    position = np.tile([look.width / 2, look.height / 2], (len(t), 1))
    if fish.head_fixed:
        return position, heading0 + yaw
    active = envelope(fish, t)
    yaw = -math.radians(fish.recoil) * active * np.sin(2 * math.pi * fish.frequency * t)
    dt = np.diff(t, prepend=t[0])
    speed = np.empty_like(t)            # first order: speeds up in a bout, glides out after
    v = 0.0 if fish.bouts else fish.speed * fish.length
    for k, (a, step) in enumerate(zip(active, dt)):
        target = fish.speed * fish.length * (a > 0)
        v += (target - v) * (1 - math.exp(-step / fish.glide_tau))
        speed[k] = v
    travelled = np.cumsum(speed * dt)
    direction = np.array([math.cos(heading0), -math.sin(heading0)])
    start = np.array([look.width / 2, look.height / 2]) - direction * (travelled[-1] / 2 - fish.length / 2)
    return start + travelled[:, None] * direction, heading0 + yaw


def _to_image(fish: Swimmer, body: np.ndarray, position: np.ndarray, heading: float) -> np.ndarray:
    """Body-frame points about 0.3 L (the recoil's centre) turned by the heading, into
    SUPERSAMPLE x image coordinates (image y points down)."""
    centre = np.array([-0.3 * fish.length, 0.0])
    c, s = math.cos(heading), math.sin(heading)
    rel = body - centre
    x = centre[0] + rel[:, 0] * c - rel[:, 1] * s
    y = centre[1] + rel[:, 0] * s + rel[:, 1] * c
    return np.column_stack([position[0] + x, position[1] - y]) * SUPERSAMPLE


def frames(fish: Swimmer):
    """Yield (time [s], grey uint8 frame) at the look's frame rate."""
    look = fish.look
    rng = np.random.default_rng(look.seed)
    bottom = bottom_image(look, rng)
    times = np.arange(int(round(fish.duration * look.fps))) / look.fps
    fine = np.arange(int(fish.duration * TRUTH_RATE) + 1) / TRUTH_RATE
    positions, headings = pose(fish, fine)
    for t in times:
        k = min(int(round(t * TRUTH_RATE)), len(fine) - 1)
        polygon = _to_image(fish, outline(fish, t), positions[k], headings[k])
        yield t, shade(cover([polygon], look.width, look.height), bottom, look, t, fish.duration, rng)


def truth(fish: Swimmer) -> dict:
    """What the analysis should find: per bout its start, end, frequency and undulation
    angle (the mean over its full beats of the peak-to-peak tail angle: beats between
    upward zero crossings as in the analysis, with the bend at full amplitude throughout;
    a beat on a bout's ramp is as small as the ramp makes it, and whether the analysis
    counts it depends on where the bout's edge falls), overall the beat-weighted means,
    the bending point [fraction of the length to the tail tip] and that length [px]."""
    fine = np.arange(int(fish.duration * TRUTH_RATE) + 1) / TRUTH_RATE
    angle = np.array([tail_angle(fish, t) for t in fine])
    full = envelope(fish, fine) >= 1.0
    bouts, weights = [], []
    for start, end in _bout_times(fish):
        inside = (fine >= start) & (fine <= end)
        t, a, steady = fine[inside], angle[inside], full[inside]
        crossings = upward_crossings(t, detrend(a))
        sweeps = []
        for c0, c1 in zip(crossings[:-1], crossings[1:]):
            beat = (t >= c0) & (t <= c1)
            if steady[beat].all():
                sweeps.append(peak_to_peak(t[beat], a[beat], 1 / (c1 - c0)))
        bouts.append({"start_s": start, "end_s": end, "frequency_hz": fish.frequency,
                      "undulation_angle_deg": math.degrees(float(np.mean(sweeps))) if sweeps else None})
        weights.append(len(sweeps))
    angles = [b["undulation_angle_deg"] for b in bouts]
    overall = sum(w * a for w, a in zip(weights, angles) if a is not None) / max(sum(weights), 1)
    return {"tail_beat_frequency_hz": fish.frequency, "undulation_angle_deg": overall, "bouts": bouts,
            "pivot_fraction": fish.tail_start * fish.length / tip_arc(fish), "length_px": tip_arc(fish),
            "fps": fish.look.fps,
            "frames": int(round(fish.duration * fish.look.fps)), "head_fixed": fish.head_fixed}
