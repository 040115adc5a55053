"""The fish's midline from its mask: skeleton, its longest path, cut at each end at the
last fork of the skeleton within END of the length (else TRIM from the end) and
continued straight to the outline: a skeleton forks into the lobes of a forked fin and
wanders at a blunt snout, while the continuation of the body's own line meets the
fin's centre, the fork, and the snout's tip; smoothed and resampled by arc length; the
local width from the distance transform (used to tell the head, the wider end, from
the tail); once the head is known, the tail's tip moved to the outline's half contrast."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from skimage.measure import find_contours
from skimage.morphology import skeletonize

from .segment import Blob

TRIM = 0.02     # of the skeleton's path cut at an end without a fork
END = 0.25      # of the skeleton's path at each end where a fork is cut off
NOTCH_DEPTH = 1.5   # px: the least depth of a notch in the outline a midline may end in
EDGE_LENGTH = 8.0   # px: the least length of a trailing edge's outline (shorter, the tail ends in a point)
EDGE_WIDTH = 4.0    # px: the least width just inside the tail's tip of an edge, not a point
NOTCH_SIDES = (2.0, 6.0)    # px along the outline either side of a notch's apex where its sides are fitted
NOTCH_ANGLE = 20.0  # deg: the least angle between those sides, whose meeting point a straight edge leaves undefined
EDGE_TURN = 60.0    # deg: how far from square to the tail's end direction a trailing edge's outline may run
NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass(frozen=True)
class Midline:
    """Midline points (n, 2) as image (x, y) [px] from one end to the other, and the
    body width at each [px]."""
    points: np.ndarray
    width: np.ndarray

    @functools.cached_property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))

    def reversed(self) -> "Midline":
        return Midline(self.points[::-1].copy(), self.width[::-1].copy())


def _longest_path(skeleton: np.ndarray) -> np.ndarray:
    """Pixels (row, col) of the longest geodesic path through the skeleton."""
    rows, cols = np.nonzero(skeleton)
    index = -np.ones((skeleton.shape[0] + 2, skeleton.shape[1] + 2), dtype=np.int64)   # padded: no bounds checks
    index[rows + 1, cols + 1] = np.arange(len(rows))
    step = np.array(NEIGHBOURS)
    near = index[rows[:, None] + 1 + step[:, 0], cols[:, None] + 1 + step[:, 1]]       # (pixels, 8) neighbours
    src, k = np.nonzero(near >= 0)
    graph = coo_matrix((np.hypot(step[k, 0], step[k, 1]), (src, near[src, k])),
                       shape=(len(rows), len(rows))).tocsr()
    first = dijkstra(graph, indices=0)
    a = int(np.argmax(np.where(np.isfinite(first), first, -1)))
    dist, pred = dijkstra(graph, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(dist), dist, -1)))
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.column_stack([rows[path], cols[path]]).astype(float)


def _extend(path: np.ndarray, mask: np.ndarray, notches: np.ndarray, reach: int = 6) -> np.ndarray:
    """Continue the path's last point along its end direction to the mask's edge, or to
    a notch of the outline ahead of it (`notches`, (k, 2) row, col): a forked fin's fork,
    which a ray from a curved peduncle misses by a pixel or two and then runs on through
    a lobe to its trailing edge."""
    end = path[-1]
    direction = end - path[max(0, len(path) - 1 - reach)]
    norm = np.linalg.norm(direction)
    if norm == 0:
        return path
    direction /= norm
    h, w = mask.shape
    steps = np.arange(1, 2 * (h + w) + 1)[:, None] * 0.5       # half-pixel steps, further than the crop reaches
    points = end + steps * direction
    rows, cols = np.round(points[:, 0]).astype(int), np.round(points[:, 1]).astype(int)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    inside[inside] = mask[rows[inside], cols[inside]] > 0
    count = int(np.argmin(inside)) if not inside.all() else len(inside)
    if len(notches) and count:
        rel = notches - end
        along, across = rel @ direction, np.abs(rel @ np.array([-direction[1], direction[0]]))
        ahead = (along > 0) & (along <= 0.5 * count + 1.0) & (across <= np.maximum(2.0, 0.5 * along))
        if ahead.any():
            apex = notches[ahead][np.argmin(along[ahead])]
            span = np.linalg.norm(apex - end)
            return np.vstack([path, end + np.arange(1, int(span / 0.5) + 1)[:, None] * 0.5 / span * (apex - end)])
    extra = points[:count]
    return np.vstack([path, extra]) if count else path


def _notches(mask: np.ndarray) -> np.ndarray:
    """(k, 2) (row, col) of the deepest point of each concavity of the outline deeper
    than NOTCH_DEPTH px (OpenCV's convexity defects of the largest contour)."""
    contours = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0]
    if not contours:
        return np.empty((0, 2))
    contour = max(contours, key=len)
    hull = np.sort(cv2.convexHull(contour, returnPoints=False), axis=0)     # sorted: the order defects needs
    defects = cv2.convexityDefects(contour, hull) if len(hull) > 3 else None
    if defects is None:
        return np.empty((0, 2))
    start, end, farthest, depth = np.asarray(defects).reshape(-1, 4).T   # depth in 1/256 px
    return contour[farthest[depth / 256.0 >= NOTCH_DEPTH], 0][:, ::-1].astype(float)


def _trimmed(path: np.ndarray, skeleton: np.ndarray) -> np.ndarray:
    """The path cut at each end: at the fork (a skeleton pixel with 3 or more
    neighbours) nearest that end within END of the arc length, else TRIM from the end;
    kept whole if fewer than 5 points would be left."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    padded = np.pad(skeleton.astype(np.uint8), 1)
    rows, cols = path[:, 0].astype(int) + 1, path[:, 1].astype(int) + 1
    neighbours = sum(padded[rows + dr, cols + dc] for dr, dc in NEIGHBOURS)
    fork = neighbours >= 3
    head_forks = np.nonzero(fork & (s <= END * s[-1]))[0]
    tail_forks = np.nonzero(fork & (s >= (1 - END) * s[-1]))[0]
    start = head_forks[0] if len(head_forks) else int(np.searchsorted(s, TRIM * s[-1]))
    stop = tail_forks[-1] + 1 if len(tail_forks) else int(np.searchsorted(s, (1 - TRIM) * s[-1], side="right"))
    return path[start:stop] if stop - start >= 5 else path


def _resample(path: np.ndarray, n: int) -> np.ndarray:
    """n points equally spaced in arc length along `path` (after a light smoothing)."""
    if len(path) >= 7:
        kernel = np.ones(5) / 5
        smooth = np.column_stack([np.convolve(np.pad(path[:, k], 2, mode="edge"), kernel, "valid") for k in (0, 1)])
        smooth[0], smooth[-1] = path[0], path[-1]       # keep the extended tips
        path = smooth
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    target = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(target, s, path[:, 0]), np.interp(target, s, path[:, 1])])


def find_midline(blob: Blob, n: int = 21) -> Midline | None:
    """The midline of the fish's shape (its core, segment.py), or None if the shape has
    no usable skeleton."""
    crop, x0, y0 = blob.core.astype(bool), blob.x0, blob.y0
    skeleton = skeletonize(crop)
    if skeleton.sum() < 3:
        return None
    path = _trimmed(_longest_path(skeleton), skeleton)
    notches = _notches(crop)
    path = _extend(_extend(path, crop, notches)[::-1], crop, notches)[::-1]
    rc = _resample(path, n)
    distance = cv2.distanceTransform(crop.astype(np.uint8), cv2.DIST_L2, 3)
    r = np.clip(np.round(rc[:, 0]).astype(int), 0, crop.shape[0] - 1)
    c = np.clip(np.round(rc[:, 1]).astype(int), 0, crop.shape[1] - 1)
    return Midline(np.column_stack([rc[:, 1] + x0, rc[:, 0] + y0]), 2.0 * distance[r, c])


def _outline_near(shade: np.ndarray, end: np.ndarray, level: float, reach: float,
                  most: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The outline of `shade` at `level` (sub-pixel, crop x, y [px]) within `reach` of
    `end` that passes nearest it, turned so that its point nearest `end` is in the middle,
    and each point's arc length from that one [px, signed]; None without an outline
    passing within `most` of `end`."""
    x0, y0 = (max(0, int(v - reach)) for v in end)
    window = shade[y0:int(end[1] + reach) + 1, x0:int(end[0] + reach) + 1]
    contours = find_contours(np.pad(window, 1), level)       # padded: closed where the window cuts the fish
    if not contours:
        return None
    near = end - [x0, y0] + 1
    outline = min(contours, key=lambda c: float(np.min(np.linalg.norm(c[:, ::-1] - near, axis=1))))[:, ::-1]
    outline = outline - 1 + [x0, y0]
    distance = np.linalg.norm(outline - end, axis=1)
    nearest = int(np.argmin(distance))
    if distance[nearest] > most:
        return None
    if np.allclose(outline[0], outline[-1]):
        outline = np.roll(outline[:-1], (len(outline) - 1) // 2 - nearest, axis=0)
        nearest = len(outline) // 2
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(outline, axis=0), axis=1))])
    return outline, s - s[nearest]


def _notch_apex(outline: np.ndarray, s: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
    """The apex of a notch of the `outline` (`_outline_near`) at the tail's end (heading
    `direction`, away from the head): where the straight lines fitted to it NOTCH_SIDES px
    either side of the point nearest the end meet, if they cross at NOTCH_ANGLE or more
    and in front of both sides (a V opening backward, a forked fin's fork), else None. The
    blur rounds the apex, and the outline there runs on into the V; the sides stay straight."""
    sides = []
    for sign in (1, -1):
        side = outline[(sign * s >= NOTCH_SIDES[0]) & (sign * s <= NOTCH_SIDES[1])]
        if len(side) < 3:
            return None
        centre = side.mean(axis=0)
        sides.append((centre, np.linalg.eigh((side - centre).T @ (side - centre))[1][:, 1]))
    (c1, u1), (c2, u2) = sides
    if np.degrees(np.arccos(min(abs(float(u1 @ u2)), 1.0))) < NOTCH_ANGLE:
        return None
    apex = c1 + np.linalg.solve(np.column_stack([u1, -u2]), c2 - c1)[0] * u1
    return apex if min((c1 - apex) @ direction, (c2 - apex) @ direction) > 0.5 else None


def _edge_middle(outline: np.ndarray, s: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
    """The middle (by arc length) of the trailing edge on the `outline` (`_outline_near`)
    at the tail's end: the run through the point nearest the end where the outline runs
    within EDGE_TURN of square to `direction`, if it is EDGE_LENGTH long or more (an
    edge, not a point), else None."""
    tangent = np.gradient(outline, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    square = np.abs(tangent @ np.array([-direction[1], direction[0]])) >= math.cos(math.radians(EDGE_TURN))
    middle = int(np.argmin(np.abs(s)))
    if not square[middle]:
        return None
    breaks = np.nonzero(~square)[0]
    first = int(breaks[breaks < middle].max()) + 1 if (breaks < middle).any() else 0
    last = int(breaks[breaks > middle].min()) - 1 if (breaks > middle).any() else len(s) - 1
    if s[last] - s[first] < EDGE_LENGTH:
        return None
    half = 0.5 * (s[first] + s[last])
    return np.array([np.interp(half, s[first:last + 1], outline[first:last + 1, k]) for k in (0, 1)])


def tip_at_half_contrast(line: Midline, blob: Blob, span: float = 3.0, most: float = 4.0) -> Midline:
    """The head-first midline with its tail tip moved onto the outline where the fish's
    shade (segment.Blob.shade) is half its peak over the last `span` px, if that outline
    passes within `most` px of the tip (the core's outline, at a lower level, lies out in
    the blurred edge and fills the apex of a forked fin's V): to the apex of a notch (a
    forked fin's fork, `_notch_apex`, within `most`); else to the middle of a trailing
    edge (a truncate or rounded fin, `_edge_middle`), the outline looked at within a
    quarter of the length; else back along the tail's end direction to half contrast, by
    at most half of `most`, where the tail is EDGE_WIDTH wide just inside its tip (a fork
    too small to fit). A tail that ends in a point (a robot's tapered tail, a larva's fin
    fold) keeps its tip. Measured on the synthetic fish (tests/test_video_fish.py,
    scripts/video_recovery.py): a fork found 0.2-0.3 px past the true one where the
    core's notch lies 1 px past it, further along the fin than the chord and so outward;
    the skeleton's straight continuation meets a wide trailing edge off its middle."""
    points = line.points
    origin = np.array([blob.x0, blob.y0], dtype=float)
    end = points[-1] - origin
    direction = end - (points[-2] - origin)
    direction = direction / max(float(np.linalg.norm(direction)), 1e-9)
    shade = blob.shade.astype(float)
    steps = np.arange(-2 * span, 2 * span + 1) * 0.5

    def sampled(points_xy: np.ndarray) -> np.ndarray:
        return map_coordinates(shade, points_xy[:, ::-1].T, order=1, mode="constant")
    along = sampled(end + steps[:, None] * direction)
    half = 0.5 * float(along[steps <= 0].max())
    tip = _outline_tip(shade, end, direction, half, most, max(3 * most, 0.25 * line.length))
    if tip is None:
        tip = _back_to_half(sampled, end, direction, steps, along, half, 0.5 * most)
    if tip is None:
        return line
    moved = points.copy()
    moved[-1] = tip + origin
    return Midline(moved, line.width)


def _outline_tip(shade: np.ndarray, end: np.ndarray, direction: np.ndarray, level: float, most: float,
                 reach: float) -> np.ndarray | None:
    """The tail tip on the outline at `level` (crop x, y [px]; looked for within `reach`)
    that passes within `most` of `end`: a notch's apex within `most` of it, else the
    middle of the trailing edge through it; None if the tail ends in neither."""
    found = _outline_near(shade, end, level, reach, most)
    if found is None:
        return None
    outline, s = found
    tip = _notch_apex(outline, s, direction)
    if tip is not None:
        return tip if np.linalg.norm(tip - end) <= most else None
    return _edge_middle(outline, s, direction)


def _back_to_half(sampled, end: np.ndarray, direction: np.ndarray, steps: np.ndarray, along: np.ndarray,
                  half: float, most: float) -> np.ndarray | None:
    """The point back along `direction` from `end` where the shade (`along`, sampled at
    `steps` px) falls from its peak behind `end` to `half`, at most `most` px back, never
    forward; None where the tail is narrower than EDGE_WIDTH 1.5 px inside its tip (a point)."""
    peak = int(np.argmax(np.where(steps <= 0, along, -1.0)))
    below = np.nonzero(along[peak:] < half)[0]
    across = np.array([-direction[1], direction[0]])
    inside = sampled(end - 1.5 * direction + np.arange(-12, 13)[:, None] * 0.5 * across)
    if not len(below) or 0.5 * np.count_nonzero(inside >= half) < EDGE_WIDTH:
        return None
    k = peak + int(below[0])
    edge = steps[k - 1] + 0.5 * (along[k - 1] - half) / (along[k - 1] - along[k])
    return end + min(max(edge, -most), 0.0) * direction


def head_first_score(line: Midline) -> float:
    """> 0 when the first end is the head: the front 10-40 % of the length is wider
    than the back 60-90 % (a fish is widest in its front half)."""
    n = len(line.width)
    front = line.width[int(0.1 * n):max(int(0.4 * n), int(0.1 * n) + 1)].mean()
    back = line.width[int(0.6 * n):max(int(0.9 * n), int(0.6 * n) + 1)].mean()
    return float(front - back)


def head_axis(pixels: np.ndarray, line: Midline, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre and unit forward direction (x, y) of the head segment: the principal axis
    of the fish's pixels ((k, 2) image x, y) within `fraction` of the length behind the snout, the cut made
    square to the axis (found twice, starting from the midline's head chord). The
    skeleton bends near the ends and with the tail; a rigid head's pixels do not."""
    snout = line.points[0]
    k = max(1, int(round(fraction * (len(line.points) - 1))))
    forward = snout - line.points[k]
    forward /= max(np.linalg.norm(forward), 1e-9)
    centre = snout
    for _ in range(2):
        behind = (snout - pixels) @ forward
        head = pixels[(behind >= 0) & (behind <= fraction * line.length)]
        if len(head) < 3:
            break
        centre = head.mean(axis=0)
        offset = head - centre
        axis = np.linalg.eigh(offset.T @ offset)[1][:, 1]        # the 2 x 2 scatter's major axis
        forward = axis if np.dot(axis, snout - centre) >= 0 else -axis
    return centre, forward
