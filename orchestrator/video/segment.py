"""Finding the fish in each frame: a background model and a threshold.

Background: per pixel, a high percentile (85 %; 15 % for a fish lighter than the
bottom, told apart by a first median model) of frames sampled over a sliding window
(default 10 s), each frame first divided by its own median grey level, so that a slow
change of the illumination cancels and a textured bottom (static) drops out; before
differencing, a frame's illumination is also matched to the background's by a smooth
quadratic gain (`relit`), for light that drifts unevenly over the frame. A dark
fish that covers a pixel in up to 85 % of the samples (a slow fish) is not in it. Foreground: |frame - background|
(both normalised), smoothed, above a threshold set from the image noise (5 robust
standard deviations, at least 5 % of the median grey), closed morphologically, holes
filled; the fish is the largest connected component (no opening: it would cut the
thin caudal fin, and the largest component already drops the noise specks).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SAMPLES_PER_WINDOW = 25
PERCENTILE = 85        # of the samples, for a dark fish (15 for a light one)
MIN_AREA_PX = 40
PAD = 2                # px of margin around the fish's bounding box


@dataclass(frozen=True)
class Blob:
    """The fish's mask cropped to its bounding box plus PAD pixels (uint8, 1 inside),
    its corner at (x0, y0) in the frame: a frame's worth of masks costs kilobytes."""
    x0: int
    y0: int
    crop: np.ndarray

    def pixels(self) -> np.ndarray:
        """(n, 2) frame coordinates (x, y) of the fish's pixels."""
        ys, xs = np.nonzero(self.crop)
        return np.column_stack([xs + self.x0, ys + self.y0]).astype(float)

    def values(self, image: np.ndarray) -> np.ndarray:
        """The pixels of a frame-sized `image` that the fish covers."""
        h, w = self.crop.shape
        return image[self.y0:self.y0 + h, self.x0:self.x0 + w][self.crop > 0]

    def contours(self) -> list:
        """The outline, in frame coordinates (OpenCV contours)."""
        return cv2.findContours(self.crop, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(self.x0, self.y0))[0]

    def centroid(self) -> np.ndarray:
        m = cv2.moments(self.crop, binaryImage=True)
        return np.array([m["m10"] / m["m00"] + self.x0, m["m01"] / m["m00"] + self.y0])


@dataclass
class Background:
    """Background estimates (normalised grey, float32) valid around frame `centres`."""
    centres: np.ndarray
    images: list[np.ndarray]
    dark_fish: bool = True

    def at(self, index: int) -> np.ndarray:
        return self.images[int(np.argmin(np.abs(self.centres - index)))]


def _median(image: np.ndarray) -> float:
    """Median grey level, from every 4th pixel of every 4th row (16x faster, same value to ~1e-3)."""
    return float(np.median(image[::4, ::4]))


def normalised(frame: np.ndarray) -> np.ndarray:
    """The frame divided by its median grey level (float32)."""
    return frame.astype(np.float32) * (1.0 / max(_median(frame), 1.0))


def background_model(frames, count: int, fps: float, window_s: float = 10.0) -> Background:
    """Sliding-window median background from the frame iterator `frames` (count frames)."""
    window = max(3, int(round(window_s * fps)))
    stride = max(1, window // SAMPLES_PER_WINDOW)
    indices, samples = [], []
    for i, frame in enumerate(frames):
        if i % stride == 0:
            indices.append(i)
            samples.append(normalised(frame))
    indices = np.asarray(indices)
    stack = np.stack(samples)
    if count <= window:
        centres = np.array([count / 2.0])
        groups = [np.ones(len(indices), bool)]
    else:
        centres = np.arange(window / 2, count - window / 2 + 1, max(1, window // 4), dtype=float)
        groups = [np.abs(indices - c) <= window / 2 for c in centres]
    median = Background(centres, [np.median(stack[g], axis=0) for g in groups])
    dark = fish_is_dark(stack, indices, median)
    level = 100 - PERCENTILE if not dark else PERCENTILE
    return Background(centres, [np.percentile(stack[g], level, axis=0).astype(np.float32) for g in groups], dark)


def fish_is_dark(stack: np.ndarray, indices: np.ndarray, median: Background) -> bool:
    """Whether the fish is darker than the bottom: the sign of the difference inside
    the largest differing blob of a few samples (majority vote)."""
    votes = []
    for k in np.linspace(0, len(stack) - 1, min(7, len(stack))).astype(int):
        diff = stack[k] - median.at(indices[k])
        blob = fish_mask(None, median.at(indices[k]), diff=diff)
        if blob is not None:
            votes.append(float(blob.values(diff).mean()) < 0)
    return not votes or np.mean(votes) >= 0.5


_CLOSE = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


def relit(image: np.ndarray, background: np.ndarray, step: int = 8) -> np.ndarray:
    """`image` (normalised) with its illumination matched to the background's: divided
    by a quadratic surface fitted to image / background on a coarse grid, the fish and
    other outliers (beyond 3 robust standard deviations) left out of the fit."""
    ratio = image[::step, ::step] / np.maximum(background[::step, ::step], 1e-3)
    ys, xs = np.mgrid[0:ratio.shape[0], 0:ratio.shape[1]]
    x, y, r = xs.ravel() / ratio.shape[1] - 0.5, ys.ravel() / ratio.shape[0] - 0.5, ratio.ravel()
    design = np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])
    keep = np.abs(r - np.median(r)) <= 3 * 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-6
    for _ in range(2):
        coef, *_ = np.linalg.lstsq(design[keep], r[keep], rcond=None)
        residual = r - design @ coef
        keep = np.abs(residual) <= 3 * 1.4826 * np.median(np.abs(residual[keep])) + 1e-6
    h, w = image.shape
    gx = np.arange(w, dtype=np.float32) / step / ratio.shape[1] - 0.5     # the grid's coordinates, per pixel
    gy = np.arange(h, dtype=np.float32) / step / ratio.shape[0] - 0.5
    c = coef.astype(np.float32)
    surface = (c[0] + c[1] * gx[None, :] + c[2] * gy[:, None] + c[3] * gx[None, :] ** 2
               + c[4] * gx[None, :] * gy[:, None] + c[5] * gy[:, None] ** 2)
    return image / np.maximum(surface, 1e-3)


def fish_mask(frame: np.ndarray | None, background: np.ndarray, diff: np.ndarray | None = None) -> Blob | None:
    """The fish in `frame` (or given its normalised difference from the background), or
    None when nothing fish-sized differs."""
    diff = relit(normalised(frame), background) - background if diff is None else diff
    diff = cv2.GaussianBlur(np.abs(diff), (5, 5), 1.0)
    level = _median(diff)
    noise = 1.4826 * _median(np.abs(diff - level))
    foreground = (diff > max(5.0 * noise + level, 0.05)).astype(np.uint8)
    foreground = cv2.morphologyEx(foreground, cv2.MORPH_CLOSE, _CLOSE)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(foreground, connectivity=8)
    if count < 2:
        return None
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[largest, cv2.CC_STAT_AREA] < MIN_AREA_PX:
        return None
    x, y, w, h = (int(stats[largest, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                                    cv2.CC_STAT_HEIGHT))
    x0, y0 = max(0, x - PAD), max(0, y - PAD)
    mask = (labels[y0:y + h + PAD, x0:x + w + PAD] == largest).astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)   # fills holes
    return Blob(x0, y0, filled)
