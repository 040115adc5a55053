"""Reading footage: a video file OpenCV decodes (mp4, avi, mov, ...) or an image
sequence (a folder of images, or a glob pattern), as grey frames, any number of times
(the analysis reads twice: background model, then tracking)."""
from __future__ import annotations

import glob
import itertools
import math
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..errors import UserError

SEEK_GAP = 64      # frames between samples from which seeking beats decoding every frame (mp4: 13-40 ms a seek)
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


@dataclass(frozen=True)
class Footage:
    """Where the frames come from, and how many, how large and how fast."""
    source: str
    video: Path | None           # a video file, or None for an image sequence
    images: tuple[Path, ...]     # the image sequence, in order
    count: int
    width: int
    height: int
    fps: float
    grey: bool = False           # a video decoded into three equal channels: one is taken, not converted

    def _grey(self, image: np.ndarray) -> np.ndarray:
        return image[..., 1] if self.grey and image.ndim == 3 else _grey(image)

    def frames(self, roi: tuple[int, int, int, int] | None = None, wanted=None,
               step: int = 1) -> Iterator[np.ndarray]:
        """Every frame, grey uint8, cropped to roi (x, y, w, h) if given; with `wanted`
        (a test of the frame index) only those, as (index, frame): the others of a video
        are decoded but not converted (grab), those of a sequence not read. A `step`
        of SEEK_GAP frames or more between the wanted ones (every step-th) seeks to each
        instead (a statistical sample: a container that seeks to a neighbouring frame
        does no harm there)."""
        crop = (slice(None), slice(None)) if roi is None else (slice(roi[1], roi[1] + roi[3]),
                                                               slice(roi[0], roi[0] + roi[2]))
        if self.video is not None:
            capture = cv2.VideoCapture(str(self.video))
            try:
                if wanted is not None and step >= SEEK_GAP:
                    for i in range(0, self.count, step):
                        capture.set(cv2.CAP_PROP_POS_FRAMES, i)
                        ok, image = capture.read()
                        if not ok:
                            return
                        yield i, self._grey(image)[crop]
                    return
                for i in itertools.count():
                    if wanted is not None and not wanted(i):
                        if not capture.grab():
                            return
                        continue
                    ok, image = capture.read()
                    if not ok:
                        return
                    yield self._grey(image)[crop] if wanted is None else (i, self._grey(image)[crop])
            finally:
                capture.release()
        for i, path in enumerate(self.images):
            if wanted is not None and not wanted(i):
                continue
            image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
            if image is None:
                raise UserError(f"{path}: not a readable image")
            if image.shape != (self.height, self.width):
                raise UserError(f"{path}: the image is {image.shape[1]}x{image.shape[0]} px, the sequence's first "
                                f"{self.width}x{self.height} px: every frame must have the same size")
            yield image[crop] if wanted is None else (i, image[crop])


def _grey(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def _channels_equal(image: np.ndarray) -> bool:
    """Whether a decoded frame is grey in three equal channels (a grey video)."""
    return image.ndim == 3 and bool((image[..., 0] == image[..., 1]).all() and (image[..., 1] == image[..., 2]).all())


def open_footage(source: str, fps: float | None = None) -> Footage:
    """The footage at `source` (video file, folder of images or glob), at `fps` frames a
    second if given (else the video's own rate); UserError if unusable."""
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise UserError(f"--fps must be a positive number of frames a second, got {fps:g}")
    path = Path(source)
    if any(ch in source for ch in "*?["):
        images = tuple(Path(p) for p in sorted(glob.glob(source)) if Path(p).suffix.lower() in IMAGE_SUFFIXES)
        if not images:
            raise UserError(f"{source}: no images match this pattern")
        return _sequence(source, images, fps)
    if path.is_dir():
        images = tuple(sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES))
        if not images:
            raise UserError(f"{source}: the folder holds no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
        return _sequence(source, images, fps)
    if not path.is_file():
        raise UserError(f"{source}: no such file or folder")
    capture = cv2.VideoCapture(str(path))
    ok, image = capture.read() if capture.isOpened() else (False, None)
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if ok else 0
    native = capture.get(cv2.CAP_PROP_FPS) if ok else 0.0
    capture.release()
    if not ok:
        raise UserError(f"{source}: not a readable video (OpenCV cannot decode it)")
    rate = fps or native
    if not rate or not rate > 0:
        raise UserError(f"{source}: the video states no frame rate; give --fps")
    if count <= 0:      # some containers do not say: count by reading
        count = sum(1 for _ in Footage(source, path, (), 0, 0, 0, rate).frames())
    return Footage(source, path, (), count, image.shape[1], image.shape[0], float(rate), _channels_equal(image))


def _sequence(source: str, images: tuple[Path, ...], fps: float | None) -> Footage:
    if fps is None:
        raise UserError(f"{source}: an image sequence has no frame rate; give --fps")
    first = cv2.imread(str(images[0]), cv2.IMREAD_GRAYSCALE)
    if first is None:
        raise UserError(f"{images[0]}: not a readable image")
    return Footage(source, None, images, len(images), first.shape[1], first.shape[0], float(fps))


def prefetched(frames: Iterator, depth: int = 8) -> Iterator:
    """The items of `frames` read ahead by a thread, at most `depth` waiting: decoding
    (which releases the GIL) overlaps the caller's work on the previous frames. The
    reader's errors are raised here; leaving the loop early stops the reader."""
    items: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end = object()

    def read() -> None:
        try:
            for item in frames:
                while not stop.is_set():
                    try:
                        items.put((item, None), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    break
        except BaseException as error:        # noqa: BLE001 - handed to the consumer
            items.put((end, error))
            return
        finally:
            close = getattr(frames, "close", None)
            if close is not None:
                close()
        items.put((end, None))

    reader = threading.Thread(target=read, name="frame-reader", daemon=True)
    reader.start()
    try:
        while True:
            item, error = items.get()
            if item is end:
                if error is not None:
                    raise error
                return
            yield item
    finally:
        stop.set()
        while reader.is_alive():          # unblock a reader waiting on a full queue
            try:
                items.get(timeout=0.1)
            except queue.Empty:
                pass
        reader.join()
