"""Finding the fish in each frame: a background model and a threshold.

Background: the per-pixel median of frames sampled over a sliding window (default
10 s), each frame first divided by its own median grey level, so that a slow change
of the illumination cancels and a textured bottom (static) drops out. A moving fish is
in few of the samples and so not in the median. Foreground: |frame - background|
(both normalised), smoothed, above a threshold set from the image noise (5 robust
standard deviations, at least 5 % of the median grey), cleaned by morphological
opening and closing, holes filled; the fish is the largest connected component.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SAMPLES_PER_WINDOW = 25
MIN_AREA_PX = 40


@dataclass
class Background:
    """Background estimates (normalised grey, float32) valid around frame `centres`."""
    centres: np.ndarray
    images: list[np.ndarray]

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
        return Background(np.array([count / 2.0]), [np.median(stack, axis=0)])
    centres = np.arange(window / 2, count - window / 2 + 1, max(1, window // 4), dtype=float)
    images = [np.median(stack[np.abs(indices - c) <= window / 2], axis=0) for c in centres]
    return Background(centres, images)


_OPEN = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
_CLOSE = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


def fish_mask(frame: np.ndarray, background: np.ndarray) -> np.ndarray | None:
    """The fish's mask (uint8, 1 inside) in `frame`, or None when nothing fish-sized differs."""
    diff = cv2.GaussianBlur(np.abs(normalised(frame) - background), (5, 5), 1.0)
    level = _median(diff)
    noise = 1.4826 * _median(np.abs(diff - level))
    foreground = (diff > max(5.0 * noise + level, 0.05)).astype(np.uint8)
    foreground = cv2.morphologyEx(foreground, cv2.MORPH_OPEN, _OPEN)
    foreground = cv2.morphologyEx(foreground, cv2.MORPH_CLOSE, _CLOSE)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(foreground, connectivity=8)
    if count < 2:
        return None
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[largest, cv2.CC_STAT_AREA] < MIN_AREA_PX:
        return None
    mask = (labels == largest).astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)   # fills holes
    return filled
