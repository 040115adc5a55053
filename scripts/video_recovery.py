"""Recovery of synthetic fish by `orchestrator analyze-video`: `python scripts/video_recovery.py`.

Draws fish the robot is not (orchestrator.video.synthetic: where the body starts to bend,
fin shape, size, bouts, head-fixed preparations, frame rates), analyses each clip and prints
the truth (from the geometry, not the images) beside what the analysis found, as a
markdown table: tail-beat frequency, undulation angle (the project's definition, from the
bending point found) and bending point. The tests hold four of these fish
(tests/test_video_fish.py); this is the wider set (docs/video.md says which the analysis
still gets more than 3 deg wrong, and why). The first set, with the tests' four fish and
the robot's rendered footage, was used to choose the bending-point estimator's two
thresholds (kinematics.GROWTH); the second (`held out`) was drawn afterwards and checked
once for them; the later changes (the envelope from the core, the tail tip on the
half-contrast outline, four slice grids, the slices' gate, the square alone) were judged
on both. The third was drawn after those and run once, as it stands. Writes only into a
temporary folder.
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from orchestrator.video.analyze import analyze  # noqa: E402
from orchestrator.video.render import Look, write_video  # noqa: E402
from orchestrator.video.synthetic import Swimmer, frames, truth  # noqa: E402
from parallel_tables import print_tables  # noqa: E402

CHOSEN_ON = {
    "tail 53 %, forked, 100 px, 50 fps": Swimmer(
        tail_start=0.53, fin="forked", length=100, frequency=3, duration=4, look=Look(fps=50, noise=3)),
    "tail 60 %, truncate, 90 px, 2 bouts, 100 fps": Swimmer(
        tail_start=0.6, fin="truncate", length=90, bouts=((0.4, 1.8), (2.6, 4.0)), duration=4.5,
        look=Look(fps=100, width=400, height=300, noise=3)),
    "tail 70 %, rounded, 140 px, 60 fps": Swimmer(
        tail_start=0.7, fin="rounded", length=140, frequency=2, duration=5, speed=0.4,
        look=Look(fps=60, noise=4, texture=8)),
    "tail 75 %, rounded, 80 px, 30 fps": Swimmer(
        tail_start=0.75, fin="rounded", length=80, frequency=1.5, amplitude=55, duration=6, look=Look(fps=30, noise=3)),
    "tail 65 %, forked, 60 px, 12 Hz, 200 fps": Swimmer(
        tail_start=0.65, fin="forked", length=60, frequency=12, amplitude=55, duration=1.5, speed=2,
        look=Look(fps=200, width=320, height=240, noise=3)),
    "tail 75 %, truncate, 150 px, head-fixed, 60 fps": Swimmer(
        tail_start=0.75, fin="truncate", length=150, head_fixed=True, frequency=2, duration=4,
        look=Look(fps=60, width=320, height=240, noise=3)),
    "tail 45 %, forked, 120 px, 60 fps": Swimmer(
        tail_start=0.45, fin="forked", length=120, frequency=2.5, duration=4, look=Look(fps=60, noise=4, texture=8)),
    "tail 70 %, forked, 90 px, 40 fps": Swimmer(
        tail_start=0.7, fin="forked", length=90, frequency=2, amplitude=45, duration=5, look=Look(fps=40, noise=3)),
}
HELD_OUT = {
    "tail 55 %, rounded, 110 px, 40 fps": Swimmer(
        tail_start=0.55, fin="rounded", length=110, frequency=2, amplitude=40, duration=5, speed=0.6,
        look=Look(fps=40, noise=4, seed=11)),
    "tail 65 %, truncate, 75 px, 2 bouts, 120 fps": Swimmer(
        tail_start=0.65, fin="truncate", length=75, frequency=4, bouts=((0.3, 1.3), (2.0, 3.0)), duration=3.5,
        look=Look(fps=120, width=400, height=300, noise=3, seed=12)),
    "tail 50 %, forked, 130 px, 30 fps": Swimmer(
        tail_start=0.5, fin="forked", length=130, frequency=1.5, amplitude=45, duration=6, speed=0.5,
        look=Look(fps=30, noise=3, seed=13)),
    "tail 72 %, forked, 100 px, 90 fps": Swimmer(
        tail_start=0.72, fin="forked", length=100, frequency=3, amplitude=50, duration=4,
        look=Look(fps=90, noise=5, texture=10, seed=14)),
    "larva: tail 40 %, 65 px, 20 Hz, 400 fps": Swimmer(
        tail_start=0.4, fin="rounded", length=65, frequency=20, amplitude=55, width=0.12, duration=1.0, speed=2,
        look=Look(fps=400, width=320, height=240, noise=3, seed=15)),
    "tail 60 %, rounded, 120 px, head-fixed, 100 fps": Swimmer(
        tail_start=0.6, fin="rounded", length=120, head_fixed=True, frequency=5, amplitude=45, duration=2,
        look=Look(fps=100, width=320, height=240, noise=3, seed=16)),
}

THIRD = {      # drawn after the slices' gate, the fork's apex and the trailing edge's middle (2026-12-21)
    "tail 48 %, truncate, 85 px, 2 bouts, 60 fps": Swimmer(
        tail_start=0.48, fin="truncate", length=85, frequency=2.5, bouts=((0.4, 2.0), (3.0, 4.6)), duration=5.0,
        look=Look(fps=60, width=480, height=360, noise=4, seed=21)),
    "tail 58 %, forked, 140 px, 45 fps": Swimmer(
        tail_start=0.58, fin="forked", length=140, frequency=1.8, amplitude=45, duration=5, speed=0.5,
        look=Look(fps=45, noise=4, texture=8, seed=22)),
    "tail 68 %, rounded, 65 px, 6 Hz, 150 fps": Swimmer(
        tail_start=0.68, fin="rounded", length=65, frequency=6, amplitude=55, duration=2, speed=1.5,
        look=Look(fps=150, width=320, height=240, noise=3, seed=23)),
    "tail 74 %, forked, 110 px, head-fixed, 50 fps": Swimmer(
        tail_start=0.74, fin="forked", length=110, head_fixed=True, frequency=2, amplitude=55, duration=4,
        look=Look(fps=50, width=320, height=240, noise=3, seed=24)),
    "tail 62 %, truncate, 120 px, 3 bouts, 8 Hz, 250 fps": Swimmer(
        tail_start=0.62, fin="truncate", length=120, frequency=8, amplitude=50,
        bouts=((0.2, 0.7), (1.1, 1.6), (2.0, 2.5)), duration=2.8, speed=1.5,
        look=Look(fps=250, width=400, height=300, noise=3, seed=25)),
    "larva: tail 35 %, 70 px, 30 Hz bouts, 500 fps": Swimmer(
        tail_start=0.35, fin="rounded", length=70, frequency=30, amplitude=55, width=0.12,
        bouts=((0.1, 0.35), (0.7, 0.95)), duration=1.1, speed=3, look=Look(fps=500, width=320, height=240, noise=3,
                                                                          seed=26)),
    "tail 52 %, rounded, 95 px, 1.2 Hz, 30 fps": Swimmer(
        tail_start=0.52, fin="rounded", length=95, frequency=1.2, amplitude=45, duration=6, speed=0.4,
        look=Look(fps=30, noise=3, seed=27)),
    "tail 71 %, truncate, 130 px, 75 fps": Swimmer(
        tail_start=0.71, fin="truncate", length=130, frequency=2.5, duration=4,
        look=Look(fps=75, noise=6, texture=10, seed=28)),
}


def recover(item: tuple[str, str, Swimmer, str]) -> str:
    """One table row: fish `index` analysed in `folder`, against its truth."""
    index, name, fish, folder = item
    video = Path(folder) / f"fish{index}.mp4"
    write_video(video, frames(fish), fish.look.fps, (fish.look.width, fish.look.height))
    found, true = analyze(str(video), video.with_suffix("")), truth(fish)
    error = found["undulation_angle_deg"] - true["undulation_angle_deg"]
    return (f"| {name} | {fish.frequency:g} | {found['tail_beat_frequency_hz']:.3f} | "
            f"{true['undulation_angle_deg']:.1f} | {found['undulation_angle_deg']:.1f} ({error:+.1f}) | "
            f"{found['bending_point_fraction']:.3f} ({true['pivot_fraction']:.3f}) |")


def main() -> None:
    print_tables(__doc__.splitlines()[0], lambda folder: [
        (title, [(f"{title[0]}{k}", name, fish, folder) for k, (name, fish) in enumerate(fish_set.items())])
        for title, fish_set in (("chosen on", CHOSEN_ON), ("held out", HELD_OUT), ("third set", THIRD))],
        "| fish | true f [Hz] | measured | true angle [deg] | measured (error) | bending point (true) |\n"
        "| --- | --- | --- | --- | --- | --- |", recover)


if __name__ == "__main__":
    main()
