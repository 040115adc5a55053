"""Swimming kinematics from midlines: per frame the body axis (from the head segment),
the tail tip's lateral displacement and the tail angle; over the video the tail-beat
frequency, amplitude, undulation angle, body wave and speed, each with an uncertainty.

Definitions (image pixels, frame times in s):
- body axis: the principal direction of the fish's pixels in the head segment
  (those nearest the first `head_fraction` of the midline), pointing to the snout;
  its origin is their centroid; lateral = the signed distance from that axis;
- tail angle: the direction from the midline point at `pivot_fraction` of the length
  (the first tail joint: the paper's undulation angle is measured there, from the body
  centre line to the tail tip) to the tail tip, against the backward body axis;
- undulation angle: the peak-to-peak tail angle of each tail-beat cycle, the angle the
  tail tip sweeps as seen from the pivot (the project's definition, robofish.tail; cycles
  between upward zero crossings of the detrended tail angle), averaged; a cycle's
  peak-to-peak is that of a 3-harmonic Fourier fit to its frames (`peak_to_peak`);
- tail amplitude: peak-to-peak lateral displacement of the tip per cycle, averaged;
- frequency: the peak of the Hann-windowed, zero-padded spectrum of the detrended tip
  displacement (parabolic interpolation), and 1 / mean period between zero crossings;
  its uncertainty is the larger of the two estimates' difference and the zero-crossing
  standard error;
- body wave: the phase of each midline point's lateral motion at the tail-beat
  frequency grows along the body; a line fitted to it where the motion is at least a
  quarter of the tip's gives the wave number k, wavelength 2 pi / k, speed f 2 pi / k.
Before that, single-frame glitches are removed from the signals (`despike`), and zero
crossings that do not bound a beat of plausible length are dropped (`regular_cycles`).
Uncertainties are standard errors over cycles (std / sqrt(n)) unless said otherwise.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.signal import detrend

from ..errors import UserError
from .midline import Midline, head_axis
from .segment import Blob

SLICE_PX = 2.0      # thickness of the body's slices square to the head's axis [px]: thinner ones go empty
GATE_PX = 1.5       # the slices' pixels lie within the midline's half width and this of it [px]
SLICES = (21, 81)   # the fewest and most slices from snout to tail tip


def slice_count(length_px: float) -> int:
    """How many slices a body `length_px` long is cut into (SLICE_PX thick, within SLICES)."""
    return int(np.clip(round(length_px / SLICE_PX), SLICES[0] - 1, SLICES[1] - 1)) + 1


@dataclass(frozen=True)
class FrameMeasure:
    """One frame's measurements [px, rad]."""
    axis_angle: float            # body axis direction in the image, atan2(-dy, dx) (0 = right, + = up)
    tip_lateral: float
    tail_angle: float
    lateral: np.ndarray          # every midline point's lateral displacement
    pivot: np.ndarray            # image point (x, y) the tail angle is measured from
    centre: np.ndarray           # the head segment's centre (x, y)
    snout_ahead: float           # how far the snout is ahead of that centre along the axis

    @property
    def forward(self) -> np.ndarray:
        """The body axis as a unit image vector (x, y) pointing forward."""
        return np.array([math.cos(self.axis_angle), -math.sin(self.axis_angle)])


def cross_sections(pixels: np.ndarray, m: FrameMeasure, snout_ahead: float, length: float, n: int,
                   line: Midline | None = None, grids: int = 1) -> np.ndarray:
    """The lateral position [px] of the centre of the fish's pixels ((k, 2) image x, y)
    in each of n slices square to the head's axis (frame measure m), at 0, 1/(n-1), ...
    1 of `length` behind a snout `snout_ahead` px ahead of the head's centre, on `grids`
    grids of slices, grid g moved back by g/grids of a slice: (grids, n). The centre line
    of a rigid body whatever its skeleton does (a wide hull's skeleton bends toward the
    tail). Given the same snout_ahead and length in every frame, the slices keep their
    place on the body: a snout found a pixel or two off, frame by frame, would otherwise
    smear a steep envelope forward. Given the frame's midline, only the pixels within its
    local half width and GATE_PX of it count: a turned fin's lobes reach forward into the
    slices in front of the fin, across the body's line (a tail bending from 75 % of an 80
    px fish, scripts/video_recovery.py: its bending point 0.033 late without)."""
    forward = m.forward
    across = np.array([-forward[1], forward[0]])
    behind = (snout_ahead - (pixels - m.centre) @ forward) / max(length, 1e-9)
    side = (pixels - m.centre) @ across
    if line is not None:
        along = (snout_ahead - (line.points - m.centre) @ forward) / max(length, 1e-9)
        order = np.argsort(along)
        middle = np.interp(behind, along[order], ((line.points - m.centre) @ across)[order])
        reach = np.interp(behind, along[order], line.width[order]) / 2 + GATE_PX
        keep = np.abs(side - middle) <= reach
        behind, side = behind[keep], side[keep]
    out = np.empty((grids, n))
    for g in range(grids):
        slot = np.round(behind * (n - 1) - g / grids).astype(int)
        inside = (slot >= 0) & (slot < n)
        count = np.bincount(slot[inside], minlength=n)
        total = np.bincount(slot[inside], weights=side[inside], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[g] = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return out


def _tail_angle(line: Midline, forward: np.ndarray, pivot_fraction: float) -> tuple[float, np.ndarray]:
    """The tail angle [rad] from the midline point at `pivot_fraction` of the length to
    the tip, against the backward body axis, and that point."""
    pts = line.points
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]) / max(line.length, 1e-9)
    pivot = np.array([np.interp(pivot_fraction, s, pts[:, k]) for k in (0, 1)])
    rel = pts[-1] - pivot
    normal = np.array([-forward[1], forward[0]])
    return math.atan2(float(rel @ normal), float(rel @ -forward)), pivot


def repivot(m: FrameMeasure, line: Midline, pivot_fraction: float) -> FrameMeasure:
    """The frame's measure with the tail angle taken from another point of the midline."""
    angle, pivot = _tail_angle(line, m.forward, pivot_fraction)
    return dataclasses.replace(m, tail_angle=angle, pivot=pivot)


def measure(blob: Blob, line: Midline, head_fraction: float, pivot_fraction: float) -> FrameMeasure:
    """Body axis, tip displacement and tail angle of the fish `blob` with its head-first midline."""
    pts = line.points
    centre, forward = head_axis(blob.pixels(), line, head_fraction)
    lateral = (pts - centre) @ np.array([-forward[1], forward[0]])
    tail_angle, pivot = _tail_angle(line, forward, pivot_fraction)
    return FrameMeasure(math.atan2(-forward[1], forward[0]), float(lateral[-1]), tail_angle, lateral, pivot,
                        centre, float((pts[0] - centre) @ forward))


def _mean_sem(values: np.ndarray) -> tuple[float, float | None]:
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float(values.mean()), None
    return float(values.mean()), float(values.std(ddof=1) / math.sqrt(len(values)))


def spectral_frequency(signal: np.ndarray, fps: float, pad: int = 8) -> tuple[float, np.ndarray, np.ndarray]:
    """Peak frequency of `signal` [Hz] (parabolic interpolation), with the spectrum (f, |X|)."""
    n = len(signal)
    spectrum = np.abs(np.fft.rfft(signal * np.hanning(n), pad * n))
    freqs = np.fft.rfftfreq(pad * n, 1.0 / fps)
    low = freqs > 1.5 / (n / fps)                   # at least 1.5 cycles in the record
    k = int(np.argmax(np.where(low, spectrum, 0.0)))
    if 0 < k < len(spectrum) - 1:
        a, b, c = np.log(spectrum[k - 1:k + 2] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float(freqs[k] + shift * (freqs[1] - freqs[0])), freqs, spectrum
    return float(freqs[k]), freqs, spectrum


def peak_frequency(signal: np.ndarray, fps: float) -> float:
    """The spectral peak [Hz] of `signal` cleaned of glitches (`despike`) and of its trend."""
    return spectral_frequency(detrend(despike(signal)), fps)[0]


def upward_crossings(times: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """Times where `signal` crosses zero upwards (linear interpolation) [s]."""
    idx = np.nonzero((signal[:-1] < 0) & (signal[1:] >= 0))[0]
    frac = -signal[idx] / (signal[idx + 1] - signal[idx])
    return times[idx] + frac * (times[idx + 1] - times[idx])


@dataclass(frozen=True)
class Cycles:
    """The tail-beat figures of a video, in pixels and degrees."""
    frequency_spectral_hz: float
    frequency_zero_crossing_hz: float
    frequency_zero_crossing_sem_hz: float | None
    frequency_uncertainty_hz: float
    cycles: int
    undulation_angle_deg: float
    undulation_angle_sem_deg: float | None
    tail_amplitude_px: float
    tail_amplitude_sem_px: float | None
    wavelength_px: float | None
    wavelength_sem_px: float | None
    spectrum: tuple[np.ndarray, np.ndarray]
    crossings: np.ndarray
    detrended_tip: np.ndarray
    detrended_angle: np.ndarray


def cycle_figures(times: np.ndarray, tip: np.ndarray, angle: np.ndarray, lateral: np.ndarray,
                  fps: float) -> Cycles:
    """Figures over the whole record; `lateral` (frames, points). UserError if it holds
    less than one tail beat."""
    tip, angle = despike(tip), despike(angle)
    tip_d, angle_d = detrend(tip), detrend(angle)
    crossings = upward_crossings(times, angle_d)
    if len(crossings) < 2:
        raise UserError(f"too few frames for one tail beat: {len(times)} frames ({times[-1] - times[0]:.2f} s) "
                        f"hold {len(crossings)} upward zero crossing(s) of the tail angle, one beat needs 2")
    f_spec, freqs, spectrum = spectral_frequency(tip_d, fps)
    crossings = regular_cycles(crossings, f_spec)
    periods = np.diff(crossings)
    periods = periods[periods <= 1.3 / f_spec]
    if len(periods) == 0:
        raise UserError(f"too few frames for one tail beat: no clean beat in {len(times)} frames")
    f_zc, sem_period = _mean_sem(periods)
    f_zc = 1.0 / f_zc
    sem_zc = None if sem_period is None else sem_period * f_zc ** 2
    amplitudes, angles = [], []
    for a, b in zip(crossings[:-1], crossings[1:]):
        if b - a > 1.3 / f_spec:          # a gap: the two crossings do not bound one beat
            continue
        inside = (times >= a) & (times <= b)
        amplitudes.append(peak_to_peak(times[inside], tip_d[inside], 1.0 / (b - a)))
        angles.append(peak_to_peak(times[inside], angle[inside], 1.0 / (b - a)))
    amp, amp_sem = _mean_sem(np.array(amplitudes))
    ang, ang_sem = _mean_sem(np.degrees(angles))
    wavelength, wavelength_sem = body_wavelength(times, lateral, f_spec)
    return Cycles(f_spec, f_zc, sem_zc, max(abs(f_spec - f_zc), sem_zc or 0.0), len(periods), ang, ang_sem,
                  amp, amp_sem, wavelength, wavelength_sem, (freqs, spectrum), crossings, tip_d, angle_d)


def despike(signal: np.ndarray, half: int = 2, limit: float = 4.0) -> np.ndarray:
    """Hampel filter: a sample further from the median of its 2 half neighbours (itself
    left out) than `limit` times their spread (robust), and than `limit` times the
    record's typical local spread, is replaced by that median (a single-frame tracking
    glitch); everything else is left as it was. Its neighbours' own spread keeps a fast
    beat that starts from rest: with the record's typical spread alone (in a record mostly
    at rest, a fraction of a pixel) the first beats of Stytra's head-restrained larva, 4
    images a beat and each image twice, were taken for glitches and its first bout was
    found a beat late."""
    out = signal.copy()
    padded = np.pad(signal, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    spread = 1.4826 * np.median(np.abs(windows - np.median(windows, axis=1)[:, None]), axis=1)
    scale = max(float(np.median(spread)), 1e-12)        # the typical local spread of the record
    others = np.delete(windows, half, axis=1)
    median = np.median(others, axis=1)
    own = 1.4826 * np.median(np.abs(others - median[:, None]), axis=1)
    bad = np.abs(signal - median) > limit * np.maximum(own, scale)
    out[bad] = median[bad]
    return out


def regular_cycles(crossings: np.ndarray, frequency: float) -> np.ndarray:
    """The crossings that bound beats of plausible length: a crossing closer than 0.7
    period to the last kept one is noise (tracking trouble) and dropped."""
    kept = [crossings[0]]
    for t in crossings[1:]:
        if t - kept[-1] >= 0.7 / frequency:
            kept.append(t)
    return np.asarray(kept)


def peak_to_peak(times: np.ndarray, signal: np.ndarray, frequency: float, harmonics: int = 3) -> float:
    """Peak-to-peak of one cycle's waveform: a least-squares Fourier series at `frequency`
    (up to `harmonics`, fewer when the cycle has few samples) evaluated finely, so that
    the peaks do not depend on where the frames fall (25 fps films a 3 Hz beat 8 times)."""
    count = min(harmonics, (len(times) - 1) // 2)
    if count < 1:
        return float(np.ptp(signal))
    def design(t):
        w = 2 * math.pi * frequency * (t - times[0])
        return np.column_stack([np.ones_like(t)] + [f(h * w) for h in range(1, count + 1) for f in (np.cos, np.sin)])
    coef, *_ = np.linalg.lstsq(design(times), signal, rcond=None)
    fine = np.linspace(times[0], times[0] + 1.0 / frequency, 200)
    return float(np.ptp(design(fine) @ coef))


def body_wavelength(times: np.ndarray, lateral: np.ndarray, frequency: float,
                    arc: np.ndarray | None = None) -> tuple[float | None, float | None]:
    """Wavelength of the body wave [in units of `arc`, default midline point spacing
    over a unit length] and its standard error, or (None, None) without a clear wave."""
    n_points = lateral.shape[1]
    arc = np.linspace(0.0, 1.0, n_points) if arc is None else arc
    phasor = (detrend(lateral, axis=0) * np.exp(-2j * math.pi * frequency * times)[:, None]).mean(axis=0)
    amplitude = np.abs(phasor)
    moving = amplitude >= 0.25 * amplitude[-1]
    first = int(np.argmax(moving))
    if not moving[first:].all() or n_points - first < 4:
        return None, None
    phase = np.unwrap(np.angle(phasor[first:]))
    s = arc[first:]
    slope, intercept = np.polyfit(s, phase, 1)
    residual = phase - (slope * s + intercept)
    if abs(slope) < 1e-9:
        return None, None
    se = math.sqrt(residual @ residual / max(len(s) - 2, 1) / ((s - s.mean()) @ (s - s.mean())))
    wavelength = 2 * math.pi / abs(slope)
    return float(wavelength), float(wavelength * se / abs(slope))


def swimming_speed(times: np.ndarray, centroids: np.ndarray) -> tuple[float, float]:
    """Speed of the centroid [px/s] from a straight-line fit, and its standard error."""
    if len(times) < 3:
        return float("nan"), float("nan")
    design = np.column_stack([times, np.ones_like(times)])
    speeds, variances = [], []
    for k in (0, 1):
        coef, res, *_ = np.linalg.lstsq(design, centroids[:, k], rcond=None)
        sigma2 = float(res[0]) / (len(times) - 2) if len(res) else 0.0
        speeds.append(coef[0])
        variances.append(sigma2 / ((times - times.mean()) @ (times - times.mean())))
    speed = math.hypot(*speeds)
    se = math.sqrt(sum(v * (c / speed) ** 2 for v, c in zip(variances, speeds))) if speed > 0 else 0.0
    return speed, se


def recoil_pivot(points: np.ndarray, forward: np.ndarray, spans: list[tuple[int, int]],
                 period: int) -> tuple[float | None, np.ndarray]:
    """The recoil's pivot of a free swimmer [fraction of the length]: the point of the
    midline that moves least sideways during the bouts, seen from the path the fish
    swims along (its midline's centroid and its head's axis each averaged over one beat,
    `period` frames, which takes the beat's own yaw and sway out), with that sideways
    motion's standard deviation along the body [px]. points: (frames, n, 2) head-first
    midlines in image px; forward: (frames, 2) the head's unit axis; spans: the bouts'
    (first, last) frames. None if no bout lasts two beats."""
    kernel = np.ones(period) / period
    sideways = []
    for first, last in spans:
        if last - first < 2 * period:
            continue
        mid, axis = points[first:last].mean(axis=1), forward[first:last]
        path = np.column_stack([np.convolve(mid[:, k], kernel, "valid") for k in (0, 1)])
        heading = np.column_stack([np.convolve(axis[:, k], kernel, "valid") for k in (0, 1)])
        heading /= np.linalg.norm(heading, axis=1, keepdims=True)
        normal = np.column_stack([-heading[:, 1], heading[:, 0]])
        start = (period - 1) // 2                         # the frames the centred averages cover
        body = points[first + start:first + start + len(path)]
        offset = np.einsum("tnk,tk->tn", body - path[:, None, :], normal)
        sideways.append(offset - offset.mean(axis=0))
    if not sideways:
        return None, np.array([])
    envelope = np.concatenate(sideways).std(axis=0)
    inner = slice(1, len(envelope) - 1)                 # the very ends wobble with the outline
    k = 1 + int(np.argmin(envelope[inner]))
    a, b, c = envelope[k - 1:k + 2]
    shift = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c > 0 else 0.0
    return float((k + shift) / (len(envelope) - 1)), envelope


# How the growth of a robot's links behind the joint is fitted (`bending_point`): its start,
# in noise levels and of the way to the envelope's peak, its end, of that way, the powers q
# tried: behind the joint's knee, where the front corner of the turned first link wobbles at
# about three times the noise just ahead of the joint and a square law from far in front fits
# as well as the links' linear swing; chosen on the tests' eight looks of the default robot
# (tests/test_video.py, the mask's envelope then), checked on six others
# (scripts/video_robot.py, docs/video.md).
JOINTED = (3.0, 0.1, 0.4, (1.0,))
# A fish's onset (`smooth_bending_point`): the growth's powers q tried, the onsets' step [of
# the length], and the envelope's relative error in the weights (its measured floor adds to
# it): 0.03-1 put the chosen-on fish's envelopes within 0.032-0.042 L (docs/video.md), 0.1 chosen.
POWERS = np.round(np.arange(1.0, 3.51, 0.1), 2)
ONSET_STEP = 0.0025
RELATIVE_ERROR = 0.1


@dataclass(frozen=True)
class Onset:
    """Where a fish's body starts to bend, as fitted by `smooth_bending_point`."""
    fraction: float        # the onset p [of the length]; 0 for a whole-body wave
    uncertainty: float     # half the width of p's profile interval [of the length]
    power: float           # the tail's growth law q
    model: str             # "stiff front" or "whole-body wave" (the smaller BIC)
    bic_margin: float      # the other model's BIC less the chosen one's (0: the envelope peaks too near the snout
    #                        for a stiff front to be fitted)


def beat_phasors(lateral: np.ndarray, times: np.ndarray, bouts: list[tuple[int, int, float]]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Each slice's lateral motion at its bout's beat frequency: per bout the Fourier
    coefficient [px] (its modulus the amplitude), (bouts, slices) complex, and the bouts'
    weights (their frames). Motion off the beat (a rigid hull's sub-pixel wobble,
    segmentation noise) averages out over the frames instead of adding to the envelope as
    it does to a standard deviation. lateral (frames, slices), NaN where a slice holds no
    pixel; bouts (first row, last row, frequency [Hz])."""
    phasors = np.empty((len(bouts), lateral.shape[1]), complex)
    for k, (first, last, frequency) in enumerate(bouts):
        x = lateral[first:last]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            x = np.nan_to_num(x - np.nanmean(x, axis=0))
        phasors[k] = 2 * (x * np.exp(-2j * math.pi * frequency * times[first:last])[:, None]).mean(axis=0)
    return phasors, np.array([last - first for first, last, _ in bouts], dtype=float)


def beat_envelope(phasors: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The beat's amplitude along the body [px]: the phasors' moduli, root-mean-square over
    the bouts with their weights."""
    return np.sqrt(weights @ np.abs(phasors) ** 2 / max(weights.sum(), 1e-300))


def smooth_bending_point(envelope: np.ndarray, arc: np.ndarray) -> Onset:
    """Where a fish's body starts to bend, from the beat's envelope [px] (`beat_envelope`)
    at fractions `arc` of the length, snout to its peak (behind it the fin's edge and the
    tip's slices fall off). Two models, fitted by weighted least squares:
    - stiff front: e = a + b s (what is left of the front's motion in the head's frame: the
      head axis's own error and a rigid hull's wobble at the beat, constant or growing
      linearly along it) plus c (s - p)^q behind an onset p;
    - whole-body wave: e = a + c s^q, bending from the snout.
    p runs over a grid (ONSET_STEP), q over POWERS, and at each the linear coefficients are
    exact (their normal equations). The weights are 1 / (floor + RELATIVE_ERROR e)^2, the
    floor the median of the envelope's lowest quarter (the stiff front's level): unweighted,
    the large motion near the peak, where the tail's law is furthest from a power (its wave,
    the fin), decides the onset, and tails from 55-75 % came out 0.04-0.09 L late. The model
    is chosen by the Bayesian information criterion (5 parameters against 3), not by a
    threshold; the onset's uncertainty is half the width of its profile interval (the onsets
    whose best weighted residual R is within n ln(R / R_min) <= 1 of the least, 68 % for
    Gaussian errors)."""
    last = int(np.argmax(envelope))
    e, s = envelope[:last + 1], arc[:last + 1]
    n = len(e)
    floor = max(float(np.median(np.sort(envelope)[:max(3, len(envelope) // 4)])), 1e-3 * float(envelope.max()))
    weight = 1.0 / (floor + RELATIVE_ERROR * e) ** 2
    onsets = np.arange(ONSET_STEP, s[-1] - 2 * (s[1] - s[0]), ONSET_STEP) if n > 4 else np.array([])
    stiff, powers = np.full(len(onsets), np.inf), np.zeros(len(onsets))
    wave, wave_power = np.inf, 0.0
    for q in POWERS:
        tail = np.maximum(s[None, :] - onsets[:, None], 0.0) ** q
        residual = _weighted_fit([np.ones(n), s], tail, e, weight)
        better = residual < stiff
        stiff[better], powers[better] = residual[better], q
        snout = float(_weighted_fit([np.ones(n)], s[None, :] ** q, e, weight)[0])
        if snout < wave:
            wave, wave_power = snout, float(q)
    bic_wave = n * math.log(max(wave, 1e-300) / n) + 3 * math.log(n)
    if not np.isfinite(stiff).any():
        return Onset(0.0, 0.0, wave_power, "whole-body wave", 0.0)      # no room for a stiff front
    i = int(np.argmin(stiff))
    bic_stiff = n * math.log(max(stiff[i], 1e-300) / n) + 5 * math.log(n)
    if bic_wave < bic_stiff:
        return Onset(0.0, 0.0, wave_power, "whole-body wave", bic_stiff - bic_wave)
    inside = onsets[n * np.log(np.maximum(stiff, 1e-300) / max(stiff[i], 1e-300)) <= 1.0]
    return Onset(float(onsets[i]), float(np.ptp(inside) / 2), float(powers[i]), "stiff front", bic_wave - bic_stiff)


def _weighted_fit(shared: list[np.ndarray], tails: np.ndarray, y: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """The weighted residual sums of squares of y (n) fitted by least squares on the
    `shared` columns (each (n,)) and one of the `tails` (m, n; m fits at once), from the
    normal equations' blocks (the tail's sums by matrix products; a ridge of 1e-10 of
    their trace for a tail that is nearly zero); inf where the tail's coefficient is not
    positive."""
    base = np.column_stack(shared)                                      # (n, k)
    k = base.shape[1]
    gram = np.empty((len(tails), k + 1, k + 1))
    gram[:, :k, :k] = (base * weight[:, None]).T @ base
    gram[:, :k, k] = gram[:, k, :k] = tails @ (base * weight[:, None])
    gram[:, k, k] = tails ** 2 @ weight
    rhs = np.empty((len(tails), k + 1))
    rhs[:, :k] = (base * weight[:, None]).T @ y
    rhs[:, k] = tails @ (weight * y)
    ridge = 1e-10 * np.trace(gram, axis1=1, axis2=2)[:, None, None] * np.eye(k + 1)
    coef = np.linalg.solve(gram + ridge, rhs[..., None])[..., 0]
    residual = (float(weight @ y ** 2) - 2 * np.einsum("mk,mk->m", coef, rhs)
                + np.einsum("mk,mkj,mj->m", coef, gram, coef))          # y'Wy - 2 b'h + b'Gb, for the b found
    return np.where(coef[:, k] > 0, np.maximum(residual, 0.0), np.inf)


def bending_point(lateral: np.ndarray, arc: np.ndarray) -> tuple[float, np.ndarray]:
    """Where a robot's tail starts to swing [fraction of the length] (its first joint),
    and the envelope: the standard deviation over the frames of the body's lateral
    position relative to the head's axis, `lateral` (frames, points; NaN ignored) at
    fractions `arc`. The noise is the envelope's median in front of where it first
    doubles its least (independent, it adds in variance: the links' own motion is
    sqrt(e^2 - noise^2)); that motion is fitted by least squares as d (s - p)^q over p
    (steps of 0.0025 L, in front of the window) and q (JOINTED) over a window behind the
    least: from the first point that stands some times above the noise (the front corner
    of a turned link wobbles) and some of the way to the envelope's peak, to the first past
    a larger part of that way. The growth is extrapolated back to where it starts, which
    the noise hides."""
    rise, start, end, powers = JOINTED
    with warnings.catch_warnings():                 # a slice no frame reaches (past a short fish's tip)
        warnings.simplefilter("ignore", RuntimeWarning)
        envelope = np.nan_to_num(np.nanstd(lateral, axis=0))
    least = int(np.argmin(envelope[:int(0.9 * len(envelope))]))
    doubled = least + int(np.argmax(envelope[least:] > 2 * envelope[least]))
    noise = float(np.median(envelope[least:max(doubled, least + 1)]))
    way = float(envelope.max()) - noise
    above = envelope[least:] > max(rise * noise, noise + start * way)
    if not above.any():
        return float(arc[least]), envelope
    first = least + int(np.argmax(above))
    past = envelope[first + 1:] > noise + end * way
    last = first + 1 + int(np.argmax(past)) if past.any() else len(envelope) - 1
    arc_fit = arc[first:last + 1]
    motion = np.sqrt(np.maximum(envelope[first:last + 1] ** 2 - noise ** 2, 0.0))
    best = (math.inf, float(arc[first]))
    for p in np.arange(arc[least], arc_fit[0], 0.0025):
        for q in powers:
            shape = (arc_fit - p) ** q
            residual = float(np.sum((shape * (shape @ motion) / (shape @ shape) - motion) ** 2))
            if residual < best[0]:
                best = (residual, float(p))
    return best[1], envelope
