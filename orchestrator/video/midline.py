"""The fish's midline from its mask: skeleton, its longest path, cut at each end at the
last fork of the skeleton within END of the length (else TRIM from the end) and
continued straight to the outline: a skeleton forks into the lobes of a forked fin and
wanders at a blunt snout, while the continuation of the body's own line meets the
fin's centre, the fork, and the snout's tip; smoothed and resampled by arc length; the
local width from the distance transform (used to tell the head, the wider end, from
the tail); once the head is known, the tail's end along the fin's line of symmetry
to where it leaves the fish (`tail_tip`)."""
from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from skimage.morphology import skeletonize

from .segment import Blob

TRIM = 0.02     # of the skeleton's path cut at an end without a fork
END = 0.25      # of the skeleton's path at each end where a fork is cut off
NOTCH_DEPTH = 1.5   # px: the least depth of a notch in the outline a midline may end in
STATION_PX = 1.0    # px between the stations along the tail where its width is summed (`_peduncle`)
ACROSS = 0.2        # of the length each side of the midline: a station's width is summed over this
CHORD_PX = 2.0      # px: a station is cut square to the midline's chord from this far ahead of it
LAG = 0.1           # of the length: a peduncle is the narrowest station from this far ahead of it
FIN_REACH = 0.3     # of the length: the fin's root is looked for in the last this of it, its pixels within this
FIN_WIDER = 1.25    # a fin is at least this many times as wide as its peduncle (a pointed one's: 1.6)
RAY_STEP_PX = 0.25  # px between the shade's samples along the fin's line of symmetry
EDGE_SEARCH_PX = 5.0    # px before the shade's first fall below half where its own level is looked for
NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass(frozen=True)
class Midline:
    """Midline points (n, 2) as image (x, y) [px] from one end to the other, the body
    width at each [px] and, head first, where its fin starts."""
    points: np.ndarray
    width: np.ndarray
    fin_root: float | None = None    # where the fin starts [of the length], once found (`tail_tip`)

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


def _arc(points: np.ndarray) -> np.ndarray:
    """Arc length [px] from the first point to each of `points` (n, 2)."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _peduncle(points: np.ndarray, sample) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(arc length [px], centre, unit tangent) of the fin's root, from the midline
    `points` (crop x, y, head first): of stations STATION_PX apart over its last
    FIN_REACH (a fish's caudal fin is shorter; a robot's jointed tail behind its narrow
    first joint, at 0.63-0.67, is no fin) that are the narrowest from LAG of the length
    ahead of them to half that behind (a pointed fin narrows again further back), the one
    that the widest station within FIN_REACH behind it exceeds the most: the peduncle
    ahead of the fin, not a narrowing where the midline has run on into a lobe of the
    fin. A station's width is where the shade is over half contrast (a translucent fin's
    too), ACROSS of the length each side, square to the midline's chord from CHORD_PX
    ahead of it; `sample` maps (k, 2) points to the shade [0, 255]. The centre is the
    shade's across the peduncle. None if no station behind it is FIN_WIDER times as
    wide: a tail that only narrows to its end, through the wiggles of its outline."""
    s = _arc(points)
    where = np.arange((1 - FIN_REACH) * s[-1], s[-1], STATION_PX)
    if len(where) < 3:
        return None
    centres = np.column_stack([np.interp(where, s, points[:, k]) for k in (0, 1)])
    lag = max(1, int(round(LAG * s[-1] / STATION_PX)))
    ahead = np.column_stack([np.interp(where - CHORD_PX, s, points[:, k]) for k in (0, 1)])
    tangent = centres - ahead
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    reach = np.arange(-ACROSS * s[-1], ACROSS * s[-1] + 0.5, 0.5)        # px across, 0.5 apart
    across = sample((centres[:, None, :] + reach[None, :, None] * normal[:, None, :]).reshape(-1, 2))
    across = across.reshape(len(where), -1)
    width = np.clip(across / 127.5, 0.0, 1.0).sum(axis=1) * 0.5      # over half contrast: a translucent fin's too
    narrowest = np.array([width[k] <= width[max(0, k - lag):k + lag // 2 + 1].min() for k in range(len(width) - 1)])
    reach_behind = int(round(FIN_REACH * s[-1] / STATION_PX))
    widest = np.array([width[k + 1:k + 1 + reach_behind].max() for k in range(len(width) - 1)])
    roots = narrowest & (widest >= FIN_WIDER * width[:-1])
    if not roots.any():
        return None
    k = int(np.argmax(np.where(roots, widest - width[:-1], -np.inf)))
    near = np.where(np.abs(reach) <= 0.5 * width[k] + EDGE_SEARCH_PX, across[k], 0.0)
    centre = centres[k] + normal[k] * float(near @ reach / max(near.sum(), 1e-9))
    return float(where[k]), centre, tangent[k]


def _fin_axis(blob: Blob, root: np.ndarray, direction: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """The fin's line of symmetry (crop x, y of its root, a unit direction away from the
    head): from the peduncle's centre `root` through the shade-weighted centre of the
    fish's pixels behind the line through `root` square to `direction`, within `reach`
    px; twice, the second time cut square to the first line. A symmetric fin's centre lies
    on its line of symmetry whatever its shape, and a rigid fin's continues the peduncle."""
    ys, xs = np.nonzero(blob.crop)
    pixels = np.column_stack([xs, ys]).astype(float)
    weight = blob.shade[ys, xs].astype(float)
    for _ in range(2):
        offset = pixels - root
        behind = (offset @ direction > 0) & (np.linalg.norm(offset, axis=1) <= reach) & (weight > 0)
        if np.count_nonzero(behind) < 3:
            break
        centre = weight[behind] @ pixels[behind] / weight[behind].sum()
        direction = (centre - root) / max(float(np.linalg.norm(centre - root)), 1e-9)
    return root, direction


def _edge_along(sample, start: np.ndarray, direction: np.ndarray, most: float) -> float | None:
    """How far [px] from `start` along `direction` the shade (`sample`) first leaves the
    fish: where it falls to half its highest within EDGE_SEARCH_PX before its first step
    below half the highest so far (the blurred edge's middle, at a translucent fin's own
    shade rather than the body's); None if it does not fall so within `most` px."""
    steps = np.arange(0.0, most, RAY_STEP_PX)
    along = sample(start + steps[:, None] * direction)
    below = np.nonzero(along < 0.5 * np.maximum.accumulate(along))[0]
    if not len(below):
        return None
    first = max(0, int(below[0]) - int(EDGE_SEARCH_PX / RAY_STEP_PX))
    peak = first + int(np.argmax(along[first:below[0]]))
    half = 0.5 * float(along[peak])
    k = peak + int(np.argmax(along[peak:] < half))
    if k == peak:
        return None
    return float(steps[k - 1] + (along[k - 1] - half) / (along[k - 1] - along[k]) * RAY_STEP_PX)


def tail_tip(line: Midline, blob: Blob) -> Midline:
    """The head-first midline ending at its tail tip: where the fin's line of symmetry
    (`_fin_axis`), from the peduncle (`_peduncle`), leaves the fish (`_edge_along` on the
    shade, segment.Blob.shade): a notched fin's notch, a square or rounded fin's middle,
    a pointed fin's point; behind the peduncle the midline runs straight along that line,
    and `fin_root` is where it starts. A tail that only narrows to its end (a robot's, a
    larva's fin fold) keeps the midline's end, on the core's outline. The skeleton's own
    end lies in one of a notched fin's lobes, the one or the other from frame to frame,
    and a ray along its end direction misses the notch on a bent tail: the fin's own
    symmetry depends on neither."""
    origin = np.array([blob.x0, blob.y0], dtype=float)
    points = line.points - origin
    shade = blob.shade.astype(float)

    def sample(xy: np.ndarray) -> np.ndarray:
        return map_coordinates(shade, xy[:, ::-1].T, order=1, mode="constant")
    s = _arc(points)
    found = _peduncle(points, sample)
    if found is None:
        return line
    root_arc, root, tangent = found
    root, direction = _fin_axis(blob, root, tangent, FIN_REACH * s[-1])
    edge = _edge_along(sample, root, direction, 2 * (s[-1] - root_arc) + 2 * EDGE_SEARCH_PX)
    if edge is None:
        return line
    ahead = s < root_arc
    path = np.vstack([points[ahead], root, root + edge * direction])
    arc = _arc(path)
    target = np.linspace(0.0, arc[-1], len(points))
    moved = np.column_stack([np.interp(target, arc, path[:, k]) for k in (0, 1)]) + origin
    width = np.interp(target / arc[-1], s / s[-1], line.width)
    return Midline(moved, width, float(arc[-2] / arc[-1]))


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
