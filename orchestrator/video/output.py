"""Images and videos written with OpenCV, checked: cv2.imwrite answers False and a
VideoWriter writes nothing (no error) when the disk is full, so an image is checked by
its answer and a video by reading its frame count back. A failure is an OSError naming
the file and what is wrong (no space left on the device, or what OpenCV could not do)."""
from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import cv2
import numpy as np

from ..results.outputs import PROBE_BYTES


def failure(path: Path, what: str) -> OSError:
    """The OSError for `path` that OpenCV could not write: no space left on its device
    when less than PROBE_BYTES are free there, else `what`."""
    path = Path(path)
    try:
        full = shutil.disk_usage(path.parent).free < PROBE_BYTES
    except OSError:
        full = False
    if full:
        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    return OSError(errno.EIO, what, str(path))


def write_image(path: Path, image: np.ndarray) -> None:
    """cv2.imwrite, raising `failure` when it writes nothing."""
    if not cv2.imwrite(str(path), image):
        raise failure(path, "OpenCV cannot write this image")


def open_video(path: Path, fourcc: str, fps: float, size: tuple[int, int], colour: bool) -> cv2.VideoWriter:
    """A cv2.VideoWriter on `path`, or `failure` when OpenCV cannot open it."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size, colour)
    if not writer.isOpened():
        raise failure(path, f"OpenCV cannot write a {fourcc} video of {size[0]}x{size[1]} px")
    return writer


def check_video(path: Path, frames: int) -> None:
    """`failure` unless the video at `path` reads back with `frames` frames (a video cut
    short by a full disk has none: its index, written last, is missing)."""
    capture = cv2.VideoCapture(str(path))
    found = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
    capture.release()
    if found != frames:
        raise failure(path, f"OpenCV wrote {found} of its {frames} frames")
