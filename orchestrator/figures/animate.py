"""Animation of a run from its run directory: the fish's real geometry (fishdraw.py)
swimming with the recorded joint angles and attitude, its trail and the current as
arrows; a camera that follows the fish.

Top view like the paper's Fig. 7 (north up, east right), 3D like Figs. 8-9 (an oblique
camera, depth down, a grid 0.5 m below the fish for depth). Frames are at the requested
frame rate, the results interpolated linearly between their rows (angles unwrapped
first). Frames are drawn with Pillow (matplotlib redraws cost about 100 ms a frame) and
streamed: a GIF through Pillow, an MP4 through the ffmpeg binary of imageio-ffmpeg.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterator

import numpy as np
from PIL import Image, ImageDraw

from robofish.kinematics import rotation_matrix
from robofish.parameters import Fish

from . import fishdraw
from ..errors import UserError
from ..results.folder import read_results
from ..results.outputs import writable, write_file
from .source import check_drawable, read_summary

VIEWS = ("top", "3d")
FORMATS = ("gif", "mp4")
SIZE = (640, 480)
# palette indices
WHITE, GRID, TRAIL, HULL, OUTLINE, TAIL, FIN, CURRENT, TEXT = range(9)
PALETTE = [255, 255, 255, 225, 225, 225, 70, 130, 200, 245, 160, 60, 120, 70, 20, 200, 40, 40, 120, 0, 0,
           120, 200, 220, 20, 20, 20]


MIN_FPS = 0.01           # frames a second: a GIF holds a frame at most 655 s, and no viewer waits longer
MAX_FRAMES = 250_000      # frames of an animation or a rendered video (10000 s at 25 fps; 1e9 fps asked 1.27 TiB)


def frames_of(frame, fps: float) -> dict[str, np.ndarray]:
    """The columns a drawing needs, at the frame times (linear interpolation); UserError
    for an --fps that is not finite, below MIN_FPS, or gives more than MAX_FRAMES frames."""
    if not (math.isfinite(fps) and fps >= MIN_FPS):
        raise UserError(f"--fps must be a finite number of at least {MIN_FPS:g} frames a second (a frame per "
                        f"{1 / MIN_FPS:g} s), got {fps:g}")
    t = frame["time"].to_numpy()
    count = math.floor((t[-1] - t[0]) * fps + 1e-9) + 1
    if count > MAX_FRAMES:
        raise UserError(f"--fps {fps:g}: {count:.3g} frames for the run's {t[-1] - t[0]:g} s, more than the "
                        f"{MAX_FRAMES} a drawing may have: lower --fps (or render a part: render-video --duration)")
    times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    out = {"time": times}
    for column in frame.columns:
        if column.startswith(("body.", "propulsion.theta_", "current.current_")):
            values = frame[column].to_numpy()
            if column in ("body.phi", "body.theta", "body.psi"):
                values = np.unwrap(values)
            out[column] = np.interp(times, t, values)
    return out


class Camera:
    """NED points [m] to pixels, following the fish: a top view or an oblique 3D view."""

    def __init__(self, view: str, scale: float, azimuth: float = math.radians(-60), elevation: float = math.radians(30)):
        self.view, self.scale = view, scale
        self.ca, self.sa, self.ce, self.se = math.cos(azimuth), math.sin(azimuth), math.cos(elevation), math.sin(elevation)
        self.centre = np.zeros(3)

    def pixels(self, ned: np.ndarray) -> list[tuple[float, float]]:
        """(3, n) NED points -> pixel coordinates."""
        d = ned - self.centre[:, None]
        north, east, up = d[0], d[1], -d[2]
        if self.view == "top":
            sx, sy = east, north
        else:
            sx = east * self.ca - north * self.sa
            depth = east * self.sa + north * self.ca
            sy = up * self.ce + depth * self.se
        return list(zip((SIZE[0] / 2 + self.scale * sx).tolist(), (SIZE[1] / 2 - self.scale * sy).tolist()))


def _ground(draw, camera: Camera, position: np.ndarray, view: str, step: float, current: np.ndarray) -> None:
    """The grid of `step` [m] (in the fish's horizontal plane for the top view, 0.5 m below
    it in 3D) and the current [m/s] as arrows on it."""
    depth = position[2] + (0.0 if view == "top" else 0.5)
    base = np.floor(position[:2] / step) * step
    for k in range(-6, 7):
        for line in ((base[0] + k * step, base[1] - 6 * step, base[0] + k * step, base[1] + 6 * step),
                     (base[0] - 6 * step, base[1] + k * step, base[0] + 6 * step, base[1] + k * step)):
            pts = camera.pixels(np.array([[line[0], line[2]], [line[1], line[3]], [depth, depth]]))
            draw.line(pts, fill=GRID)
    speed = float(np.linalg.norm(current))
    if speed > 1e-9:
        arrow = current / speed * step * 0.6
        for a in range(-3, 4):
            for b in range(-3, 4):
                start = np.array([base[0] + a * 2 * step, base[1] + b * 2 * step, depth])
                tip = start + arrow
                side = np.array([-arrow[1], arrow[0], 0.0]) * 0.25
                pts = camera.pixels(np.column_stack((start, tip, tip - 0.3 * arrow + side, tip,
                                                     tip - 0.3 * arrow - side)))
                draw.line(pts, fill=CURRENT, width=2)


def _frames(data: dict, fish: Fish, view: str, window: float) -> Iterator[Image.Image]:
    joints = len(fish.link_lengths)
    camera = Camera(view, SIZE[0] / window)
    hx, hy = fishdraw.hull_outline(fish)
    zeros = np.zeros_like(hx)
    current = np.array([float(np.mean(data.get(f"current.current_{c}", [0.0]))) for c in ("north", "east", "down")])
    speed = float(np.linalg.norm(current))
    step = window / 5
    for i in range(len(data["time"])):
        position = np.array([data["body.x"][i], data["body.y"][i], data["body.z"][i]])
        camera.centre = position
        image = Image.new("P", SIZE, WHITE)
        image.putpalette(PALETTE)
        draw = ImageDraw.Draw(image)
        _ground(draw, camera, position, view, step, current)
        trail = np.vstack((data["body.x"][:i + 1], data["body.y"][:i + 1], data["body.z"][:i + 1]))[:, ::2]
        if trail.shape[1] > 1:
            draw.line(camera.pixels(trail), fill=TRAIL, width=2)
        rot = rotation_matrix(data["body.phi"][i], data["body.theta"][i], data["body.psi"][i])
        place = lambda pts: camera.pixels(rot @ pts + position[:, None])  # noqa: E731
        theta = np.array([data[f"propulsion.theta_{j}"][i] for j in range(1, joints + 1)])
        tx, ty = fishdraw.tail_chain(fish, theta)
        hull_top = place(np.vstack((hx, hy, zeros)))
        draw.polygon(hull_top, fill=HULL, outline=OUTLINE)
        if view == "3d":
            draw.line(place(np.vstack((hx, zeros, hy))), fill=OUTLINE, width=1)
        gx, gy = fishdraw.gill_line(fish)
        draw.line(place(np.vstack((gx, gy, np.zeros(2)))), fill=OUTLINE, width=1)
        tail_pts = place(np.vstack((tx, ty, np.zeros_like(tx))))
        draw.line(tail_pts[:-1], fill=TAIL, width=3)
        for x, y in tail_pts[:-2]:                        # the servos at the joints (Fig. 6)
            draw.ellipse((x - 2.5, y - 2.5, x + 2.5, y + 2.5), fill=OUTLINE)
        half = 0.5 * fish.fin_span
        fin = np.array([[tx[-2], tx[-1], tx[-1], tx[-2]], [ty[-2], ty[-1], ty[-1], ty[-2]],
                        [-0.3 * half, -half, half, 0.3 * half]])
        if view == "3d":
            draw.polygon(place(fin), fill=FIN, outline=FIN)
        else:                                             # seen from above the fin is its chord
            draw.line(tail_pts[-2:], fill=FIN, width=5)
        draw.text((8, 8), f"t = {data['time'][i]:6.2f} s   u = {data['body.u'][i]:.2f} m/s   "
                          f"depth {position[2]:.2f} m" + (f"   current {speed:.2f} m/s" if speed > 1e-9 else ""),
                  fill=TEXT)
        draw.text((8, SIZE[1] - 18), f"{view} view, grid {step:.2f} m", fill=TEXT)
        yield image


def animate(run_dir: Path, view: str = "top", fmt: str = "gif", fps: float = 25.0,
            progress: bool = True) -> Path:
    """Render the run in `run_dir` to `animation_<view>.<fmt>` there (written whole or
    not at all, to a temporary name of this process); returns its path."""
    if view not in VIEWS or fmt not in FORMATS:
        raise UserError(f"view must be one of {', '.join(VIEWS)} and format one of {', '.join(FORMATS)}")
    run_dir = Path(run_dir)
    frame, _ = read_results(run_dir)
    fish = fishdraw.run_fish(read_summary(run_dir, required=False))
    joints = [f"propulsion.theta_{j}" for j in range(1, len(fish.link_lengths) + 1)]
    check_drawable(frame, [f"body.{n}" for n in ("x", "y", "z", "phi", "theta", "psi", "u")] + joints,
                   run_dir / "results.csv")
    data = frames_of(frame, fps)
    frames = _frames(data, fish, view, window=max(1.0, 4.0 * fish.total_length))
    count = len(data["time"])
    path = writable(run_dir, "animate") / f"animation_{view}.{fmt}"
    if progress:
        from tqdm import tqdm
        frames = iter(tqdm(frames, total=count, unit="frame", desc=f"rendering {view}", leave=False))

    def write(tmp: Path) -> None:
        if fmt == "gif":
            first = next(frames)
            first.save(tmp, format="GIF", save_all=True, append_images=frames, duration=int(round(1000 / fps)),
                       loop=0, optimize=False)
            return
        import imageio_ffmpeg
        writer = imageio_ffmpeg.write_frames(str(tmp), SIZE, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                             macro_block_size=8, quality=7)
        writer.send(None)
        try:
            for image in frames:
                writer.send(image.convert("RGB").tobytes())
        finally:
            writer.close()
    return write_file(path, write)
