"""Real fish footage through `orchestrator analyze-video`: `python scripts/real_footage.py`.

The clips are the example videos that Stytra (Štih, Petrucco et al. 2019, PLoS Comput Biol;
GPL-3.0) ships in its wheel on PyPI: a head-restrained larval zebrafish at 200 frames/s
(stytra/examples/assets/fish_compressed.h5, 220 frames of 148x70 px) and a free-swimming
one at 500 frames/s (fish_free_compressed.h5, 385 frames of 210x80 px). They are fetched
with `pip download stytra==0.8.34` into a cache (default ~/.cache/robofish/footage) and
written out as PNG frames; nothing of them is committed here. Reading the HDF5 files needs
h5py (the `footage` extra). Prints the analysis beside the frequencies measured by hand.

Hand measurement (head-restrained clip, frame by frame, tail tip above / below the body
axis): the clip repeats every frame twice (100 distinct images a second), so extremes are
read to +-1 frame. Bout 1: tip-up extremes at frames 21.5, 27.5, 33.5, 41.5, 51.5, 60.5
(5 cycles in 39 frames: 25.6 Hz), tip-down at 25.5 ... 65.5 (5 cycles in 40 frames:
25.0 Hz), so 25.3 Hz; bout 2: tip-up at 180.5 ... 210.5 (4 cycles in 30 frames: 26.7 Hz),
tip-down at 184.5 ... 206.5 (3 cycles in 22 frames: 27.3 Hz), so 27.0 Hz.
Free-swimming clip (frames cropped around the head, the tip read against the head's
line): tip-up phases centred at frames 156.5, 174, 193.5, 212.5 (3 cycles in 56
frames: 26.8 Hz), tip-down at 148.5, 167, 187, 207 (3 cycles in 58.5 frames: 25.6 Hz),
so 26.2 Hz, +-0.9 Hz (a phase's centre read to +-1.5 frames; the head yaws, so the
reference line turns with it).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from orchestrator.video.analyze import analyze  # noqa: E402

WHEEL = "stytra==0.8.34"
CLIPS = {   # name: (file in the wheel, frames a second, hand-measured frequencies per bout [Hz])
    "head-restrained": ("stytra/examples/assets/fish_compressed.h5", 200.0, (25.3, 27.0)),
    "free-swimming": ("stytra/examples/assets/fish_free_compressed.h5", 500.0, (26.2,)),
}


def fetch(cache: Path) -> dict[str, Path]:
    """The clips as folders of PNG frames in `cache` (downloaded and converted once)."""
    import cv2
    import h5py
    folders = {name: cache / name for name in CLIPS}
    if all((folder / "done").exists() for folder in folders.values()):
        return folders
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--quiet", "-d", tmp, WHEEL],
                       check=True)
        wheel = next(Path(tmp).glob("stytra-*.whl"))
        with zipfile.ZipFile(wheel) as archive:
            for name, (member, _, _) in CLIPS.items():
                archive.extract(member, tmp)
                video = h5py.File(Path(tmp) / member, "r")["video"][:]
                folders[name].mkdir(parents=True, exist_ok=True)
                for i, frame in enumerate(video):
                    cv2.imwrite(str(folders[name] / f"frame_{i:04d}.png"), frame)
                (folders[name] / "done").write_text(f"{len(video)} frames from {wheel.name}:{member}\n")
    return folders


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "robofish" / "footage")
    parser.add_argument("--out", type=Path, default=Path("runs") / "real_footage")
    args = parser.parse_args(argv)
    folders = fetch(args.cache)
    print("| clip | fps | bouts (s) | measured per bout [Hz] | by hand [Hz] | overall [Hz] | undulation [deg] | "
          "bending point [L] | recoil pivot [L] | preparation |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, (_, fps, hand) in CLIPS.items():
        report = analyze(str(folders[name]), args.out / name, fps=fps)
        bouts = ", ".join(f"{b['start_s']:.2f}-{b['end_s']:.2f}" for b in report["bouts"])
        per_bout = ", ".join("-" if b["tail_beat_frequency_hz"] is None else f"{b['tail_beat_frequency_hz']:.1f}"
                             for b in report["bouts"])
        figures = report if report["reliable"] else report["unreliable_estimates"]
        print(f"| {name} | {fps:g} | {bouts} | {per_bout} | {', '.join(f'{f:.1f}' for f in hand) or 'not measured'} "
              f"| {figures['tail_beat_frequency_hz']:.1f}{'' if report['reliable'] else ' (unreliable)'} "
              f"| {figures['undulation_angle_deg']:.1f} | {report['bending_point_fraction']:.2f} "
              f"| {'-' if report['recoil_pivot_fraction'] is None else format(report['recoil_pivot_fraction'], '.2f')} "
              f"| {report['preparation']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
