"""Finding the fish in each frame: a background model and a threshold.

Background: per pixel, a high percentile (85 %; 15 % for a fish lighter than the
bottom, told apart by the sign of the strongest contrast) of 25 frames sampled over a
sliding window (default 10 s; over a shorter clip, its own length), each frame first
divided by its own median grey level, so that a slow
change of the illumination cancels and a textured bottom (static) drops out; before
differencing, a frame's illumination is also matched to the background's by a smooth
quadratic gain (`relit`), for light that drifts unevenly over the frame. A dark fish
that covers a pixel in up to 85 % of the samples (a slow fish) is not in it. A fish
that keeps still for longer (resting, or held by the head) is in it: `repair` finds it
there by its local contrast (darker than the bottom's local maximum over a square
wider than a fish): its core above 5 robust standard deviations, grown into the region
above 2 by at most EDGE_PX, its blurred edge (a dark patch of a textured bottom that the
lower threshold joins to it stays, else it would stand out of every frame as part of the
fish), and paints the bottom back in from around it (Telea's inpainting). Foreground:
|frame - background| (both normalised), smoothed, above a threshold set from the image
noise (5 robust standard deviations, at least 5 % of the median grey), closed
morphologically, holes filled; the fish is the connected component that differs most
from the bottom, its difference summed over its pixels (no opening: it would cut the
thin caudal fin, and the choice already drops the noise specks; a faint, broad
difference such as a vignette's darkened corner can outgrow a larva, not outweigh it).
After the first detection only a box around the last one is searched
(`Finder`), the whole frame again when the fish is lost or touches the box's edge.
That mask reaches out into the blurred edge, 1-1.5 px beyond the fish: it fills the V of a
forked fin and merges a turned lobe with the body. The midline is found on the fish's
`core`: the mask where the difference stands at least CORE_LEVEL of the way from the
bottom's level to the fish's own contrast (its 90th percentile), joined to a 3 px band
along the mask's skeleton, so that a thin, faint tail (a robot's blurred links, a larva's
fin fold), which that level would cut, stays whole.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from skimage.morphology import skeletonize

from .frames import prefetched

SAMPLES_PER_WINDOW = 25
MAX_BACKGROUNDS = 48      # background images held for a clip (each frame-sized, float32)
REPAIR_SIZE = 151         # px: the largest square the local contrast of a still fish is taken over
PERCENTILE = 85        # of the samples, for a dark fish (15 for a light one)
MIN_AREA_PX = 40
MIN_CONTRAST = 0.05    # of the median grey: the least difference taken for a fish
PAD = 2                # px of margin around the fish's bounding box
EDGE_PX = 3            # px a still fish's painted region reaches beyond its core, into the low threshold
CORE_LEVEL = 0.3       # of the fish's contrast above the bottom: the core's outline (chosen on the fish of
#                        scripts/video_recovery.py's first set among 0.2, 0.3 and 0.4; checked on its second)


@dataclass(frozen=True)
class Blob:
    """The fish's mask cropped to its bounding box plus PAD pixels (uint8, 1 inside),
    its corner at (x0, y0) in the frame, its core (the same crop, module docstring) and
    its shade (the same crop's difference from the bottom, for the tail tip's sub-pixel
    edge, midline.tail_tip): a frame's worth of masks costs kilobytes."""
    x0: int
    y0: int
    crop: np.ndarray
    core: np.ndarray
    shade: np.ndarray            # the smoothed difference from the bottom: 0 at its level, 255 at the fish's

    def pixels(self, core: bool = False) -> np.ndarray:
        """(n, 2) frame coordinates (x, y) of the fish's pixels (of its core, if `core`)."""
        ys, xs = np.nonzero(self.core if core else self.crop)
        return np.column_stack([xs + self.x0, ys + self.y0]).astype(float)

    def values(self, image: np.ndarray) -> np.ndarray:
        """The pixels of a frame-sized `image` that the fish covers."""
        h, w = self.crop.shape
        return image[self.y0:self.y0 + h, self.x0:self.x0 + w][self.crop > 0]

    def contours(self) -> list:
        """The outline, in frame coordinates (OpenCV contours)."""
        return cv2.findContours(self.crop, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(self.x0, self.y0))[0]

    def reaches_edge(self, shape: tuple[int, int]) -> bool:
        """Whether the fish touches the edge of a frame of `shape` (rows, cols): partly out of view."""
        h, w = self.crop.shape
        return bool((self.x0 == 0 and self.crop[:, 0].any()) or (self.y0 == 0 and self.crop[0].any())
                    or (self.x0 + w >= shape[1] and self.crop[:, shape[1] - 1 - self.x0].any())
                    or (self.y0 + h >= shape[0] and self.crop[shape[0] - 1 - self.y0].any()))

    def centroid(self) -> np.ndarray:
        m = cv2.moments(self.crop, binaryImage=True)
        return np.array([m["m10"] / m["m00"] + self.x0, m["m01"] / m["m00"] + self.y0])


@dataclass
class Background:
    """Background estimates (normalised grey, float32) valid around frame `centres`."""
    centres: np.ndarray
    images: list[np.ndarray]

    def at(self, index: int) -> np.ndarray:
        return self.images[int(np.argmin(np.abs(self.centres - index)))]


def _median(image: np.ndarray) -> float:
    """Median grey level, from every 4th pixel of every 4th row (16x faster, same value to
    ~1e-3); of 8-bit grey by counting (exact, a tenth of a sort's time)."""
    sample = image[::4, ::4].ravel()
    if sample.dtype != np.uint8:
        return _middle(sample)
    below = np.cumsum(np.bincount(sample, minlength=256))        # below[v]: samples <= v
    n = len(sample)
    return 0.5 * float(np.searchsorted(below, (n - 1) // 2, side="right") + np.searchsorted(below, n // 2, side="right"))


def normalised(frame: np.ndarray) -> np.ndarray:
    """The frame divided by its median grey level (float32)."""
    return frame.astype(np.float32) * (1.0 / max(_median(frame), 1.0))


def _centres(count: int, window: int) -> np.ndarray:
    """Frames the background images are made for: every quarter window, at most
    MAX_BACKGROUNDS over the clip (memory bounded for long clips)."""
    if count <= window:
        return np.array([count / 2.0])
    spacing = max(1, window // 4, int(math.ceil((count - window) / (MAX_BACKGROUNDS - 1))))
    return np.arange(window / 2, count - window / 2 + 1, spacing, dtype=float)


def background_model(footage, roi, window_s: float = 10.0) -> Background:
    """Sliding-window percentile background of the footage (frames.Footage) in `roi`,
    its sampled frames read once; only the samples of one window are held at a time."""
    count, fps = footage.count, footage.fps
    window = max(3, int(round(window_s * fps)))
    stride = max(1, min(window, count) // SAMPLES_PER_WINDOW)      # a clip shorter than the window: over its length
    centres = _centres(count, window)
    half = window / 2 if len(centres) > 1 else float("inf")
    samples: list[tuple[int, np.ndarray]] = []
    images, dark, next_centre = [], None, 0

    def emit() -> None:
        nonlocal dark, next_centre
        c = centres[next_centre]
        group = np.stack([image for i, image in samples if abs(i - c) <= half])
        if dark is None:
            dark = fish_is_dark(group)
        image, seen = np.percentile(group, [PERCENTILE, 100] if dark else [100 - PERCENTILE, 0], axis=0)
        images.append(repair(image.astype(np.float32), seen.astype(np.float32), dark))
        next_centre += 1
        while samples and next_centre < len(centres) and samples[0][0] < centres[next_centre] - half:
            samples.pop(0)

    for i, frame in prefetched(footage.frames(roi, wanted=lambda i: i % stride == 0, step=stride)):
        samples.append((i, normalised(frame)))
        while next_centre < len(centres) and i + stride > centres[next_centre] + half:
            emit()
    while next_centre < len(centres):
        emit()
    return Background(centres, images)


def fish_is_dark(stack: np.ndarray) -> bool:
    """Whether the fish is darker than the bottom: in most of a few samples (normalised,
    smoothed over 5x5 px) the darkest pixel lies further below the median grey (1) than
    the brightest above it, of the samples that differ from it by MIN_CONTRAST (a bare
    bottom, the fish gone or not yet there, has no say; dark when none does). The fish is
    the strongest contrast of a frame, whether it moves or not (a vote on differences
    between frames is fooled by a tail that leaves its resting place: that place turns
    lighter)."""
    votes = []
    for k in np.linspace(0, len(stack) - 1, min(7, len(stack))).astype(int):
        smooth = cv2.GaussianBlur(stack[k], (5, 5), 1.0)
        low, high = 1.0 - float(smooth.min()), float(smooth.max()) - 1.0
        if max(low, high) > MIN_CONTRAST:                 # a frame without a fish (a bare bottom) has no say
            votes.append(low > high)
    return bool(np.mean(votes) >= 0.5) if votes else True


def _square(shape: tuple[int, int]) -> np.ndarray:
    """A square wider than a fish seen whole in the frame: half the frame's smaller side
    (odd, at most REPAIR_SIZE px)."""
    size = min(REPAIR_SIZE, min(shape) // 2) | 1
    return cv2.getStructuringElement(cv2.MORPH_RECT, (size, size))


def repair(background: np.ndarray, seen: np.ndarray, dark: bool) -> np.ndarray:
    """The background with a fish that kept still in it painted over by the bottom
    around it; unchanged where nothing fish-like stands out of its surroundings. `seen`:
    each pixel's sample furthest from the fish's shade (the lightest, for a dark fish);
    where it stands out of the background the fish was there only part of the time (a
    slow fish's faint trace), so those pixels are the fish's however far from its core."""
    op = cv2.MORPH_CLOSE if dark else cv2.MORPH_OPEN
    contrast = np.abs(cv2.morphologyEx(background, op, _square(background.shape)) - background)
    contrast = cv2.GaussianBlur(contrast, (5, 5), 1.0)
    high = contrast > max(_robust_level(contrast, 5.0), MIN_CONTRAST)
    if not high.any():
        return background
    low = (contrast > _robust_level(contrast, 2.0)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(low, connectivity=8)
    seeded = np.unique(labels[high])
    keep = [k for k in seeded if k > 0 and stats[k, cv2.CC_STAT_AREA] >= MIN_AREA_PX]
    if not keep:
        return background
    joined = np.isin(labels, keep)
    core = (high & joined).astype(np.uint8)
    left = np.abs(seen - background)
    trace = (joined & (left > max(_robust_level(left, 5.0), MIN_CONTRAST))).astype(np.uint8)
    parked = cv2.dilate(_grown(core, low, EDGE_PX) | trace, _CLOSE)
    scale = 10000.0                             # inpainting works on 8 or 16 bits: normalised grey x 1e4
    image = np.clip(background * scale, 0, 65535).astype(np.uint16)
    painted = cv2.inpaint(image, parked, 5, cv2.INPAINT_TELEA).astype(np.float32) / scale
    return np.where(parked > 0, painted, background).astype(np.float32)


def _robust_level(values: np.ndarray, deviations: float) -> float:
    """The image's typical value plus `deviations` robust standard deviations (median and
    scaled median absolute deviation, of a sample of its pixels)."""
    level = _median(values)
    return level + deviations * 1.4826 * _median(np.abs(values - level))


_CLOSE = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


def _grown(seed: np.ndarray, within: np.ndarray, steps: int) -> np.ndarray:
    """`seed` grown by `steps` pixels, each step one pixel (8-connected) and only into
    `within` (uint8 masks): a geodesic dilation, so that a region joined to the seed by a
    low threshold is taken only as far as the seed's own blurred edge reaches."""
    grown = seed
    for _ in range(steps):
        grown = cv2.dilate(grown, _SQUARE_3) & within
    return grown


_SQUARE_3 = np.ones((3, 3), np.uint8)


def relit(image: np.ndarray, background: np.ndarray, step: int = 8) -> np.ndarray:
    """`image` (normalised) with its illumination matched to the background's: divided
    by a quadratic surface fitted to image / background on a coarse grid, the fish and
    other outliers (beyond 3 robust standard deviations) left out of the fit."""
    ratio = image[::step, ::step] / np.maximum(background[::step, ::step], 1e-3)
    design, r = _quadratic_design(*ratio.shape), ratio.ravel()
    level = _middle(r)
    keep = np.abs(r - level) <= 3 * 1.4826 * _middle(np.abs(r - level)) + 1e-6
    for _ in range(2):
        kept = design[keep]            # normal equations: a 6 x 6 solve (lstsq's SVD costs ms a frame)
        coef = np.linalg.solve(kept.T @ kept + 1e-9 * np.eye(6), kept.T @ r[keep])
        residual = r - design @ coef
        keep = np.abs(residual) <= 3 * 1.4826 * _middle(np.abs(residual[keep])) + 1e-6
    h, w = image.shape
    gx = np.arange(w, dtype=np.float32) / step / ratio.shape[1] - 0.5     # the grid's coordinates, per pixel
    gy = np.arange(h, dtype=np.float32) / step / ratio.shape[0] - 0.5
    c = coef.astype(np.float32)
    # the surface as a product (h x 3)(3 x w): [1, y, y^2] by [c0 + c1 x + c3 x^2, c2 + c4 x, c5]
    rows = np.column_stack([np.ones_like(gy), gy, gy * gy])
    cols = np.vstack([c[0] + c[1] * gx + c[3] * gx * gx, c[2] + c[4] * gx, np.full_like(gx, c[5])])
    surface = rows @ cols
    if surface.min() < 1e-3:                    # np.maximum costs more than the rest: only when needed
        surface = np.maximum(surface, 1e-3)
    return image / surface


@functools.lru_cache(maxsize=64)
def _quadratic_design(rows: int, cols: int) -> np.ndarray:
    """Columns 1, x, y, x^2, xy, y^2 of a rows x cols grid spanning -0.5 .. 0.5 (row-major)."""
    ys, xs = np.mgrid[0:rows, 0:cols]
    x, y = xs.ravel() / cols - 0.5, ys.ravel() / rows - 0.5
    return np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])


def _middle(values: np.ndarray) -> float:
    """The median of a 1-D array (np.median without its general-purpose overhead)."""
    n = len(values)
    part = np.partition(values, [(n - 1) // 2, n // 2])
    return 0.5 * (float(part[(n - 1) // 2]) + float(part[n // 2]))


def fish_mask(frame: np.ndarray, background: np.ndarray,
              box: tuple[int, int, int, int] | None = None) -> Blob | None:
    """The fish in `frame`, or None when nothing fish-sized differs from the background;
    only inside `box` (x0, y0, x1, y1) if given."""
    x0, y0 = (box[0], box[1]) if box is not None else (0, 0)
    gain = 1.0 / max(_median(frame), 1.0)            # normalised by the whole frame's median grey
    if box is not None:
        frame, background = frame[box[1]:box[3], box[0]:box[2]], background[box[1]:box[3], box[0]:box[2]]
    diff = relit(frame.astype(np.float32) * gain, background) - background
    diff = cv2.GaussianBlur(np.abs(diff), (5, 5), 1.0)
    level = _median(diff)
    noise = 1.4826 * _median(np.abs(diff - level))
    foreground = (diff > max(5.0 * noise + level, MIN_CONTRAST)).astype(np.uint8)
    foreground = cv2.morphologyEx(foreground, cv2.MORPH_CLOSE, _CLOSE)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(foreground, connectivity=8)
    if count < 2:
        return None
    largest = 1 + int(np.argmax(np.bincount(labels.ravel(), weights=diff.ravel(), minlength=count)[1:]))
    if stats[largest, cv2.CC_STAT_AREA] < MIN_AREA_PX:
        return None
    x, y, w, h = (int(stats[largest, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                                    cv2.CC_STAT_HEIGHT))
    cx, cy = max(0, x - PAD), max(0, y - PAD)
    mask = _filled(labels[cy:y + h + PAD, cx:x + w + PAD] == largest)
    near = diff[cy:y + h + PAD, cx:x + w + PAD]
    contrast = float(np.percentile(near[mask > 0], 90))
    shade = np.clip((near - level) / max(contrast - level, 1e-9) * 255.0, 0, 255).astype(np.uint8)
    return Blob(cx + x0, cy + y0, mask, _core(mask, near, level, contrast), shade)


def _filled(mask: np.ndarray) -> np.ndarray:
    """The mask (one component) with its holes filled (uint8)."""
    mask = mask.astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled


def _core(mask: np.ndarray, diff: np.ndarray, level: float, contrast: float) -> np.ndarray:
    """The fish's core in its mask (module docstring): `diff` the smoothed difference
    from the bottom over the mask's crop, `level` the bottom's own, `contrast` the fish's;
    its largest component."""
    sharp = (diff > level + CORE_LEVEL * (contrast - level)) & (mask > 0)
    spine = cv2.dilate(skeletonize(mask > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    count, labels, stats, _ = cv2.connectedComponentsWithStats((sharp | (spine & (mask > 0))).astype(np.uint8),
                                                                connectivity=8)
    return _filled(labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))) if count > 1 else mask


class Finder:
    """The fish frame after frame: searched in a box around its last bounding box (half
    its longer side of margin), the whole frame at the start and when the fish is lost or
    reaches the box's edge (the first detection, and after it swam out of the box)."""

    def __init__(self, background: Background):
        self.background = background
        self.last: Blob | None = None

    def __call__(self, index: int, frame: np.ndarray) -> Blob | None:
        background = self.background.at(index)
        if self.last is not None:
            h, w = self.last.crop.shape
            margin = max(h, w, 32) // 2
            box = (max(0, self.last.x0 - margin), max(0, self.last.y0 - margin),
                   min(frame.shape[1], self.last.x0 + w + margin), min(frame.shape[0], self.last.y0 + h + margin))
            blob = fish_mask(frame, background, box=box)
            if blob is not None and not _touches(blob, box, frame.shape):
                self.last = blob
                return blob
        self.last = fish_mask(frame, background)
        return self.last


def _touches(blob: Blob, box: tuple[int, int, int, int], shape: tuple[int, int]) -> bool:
    """Whether the blob reaches an edge of the box that is not the frame's edge."""
    h, w = blob.crop.shape
    return ((blob.x0 <= box[0] and box[0] > 0) or (blob.y0 <= box[1] and box[1] > 0)
            or (blob.x0 + w >= box[2] and box[2] < shape[1]) or (blob.y0 + h >= box[3] and box[3] < shape[0]))
