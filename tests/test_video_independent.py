"""The independent fish generator of issue 36 (scripts/independent_fish.py), whose draws
test the video analysis on rules it was not built on (docs/video.md): its truth against
the geometry it draws, and the analysis of a short fast clip from its first frame."""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from orchestrator.video.analyze import Settings, analyze, orient, track
from orchestrator.video.frames import open_footage
from orchestrator.video.midline import tail_tip
from orchestrator.video.segment import fish_is_dark
from scripts.independent_fish import (ACCEPTANCE, DEVELOPMENT, FIFTH, FIN, FOURTH, SECOND, THIRD, Fish, body_outline,
                                     centre_line, draw, drawn_set, drawn_tips, truth)


def test_a_still_tail_gives_the_bending_point_on_the_straight_body_and_no_angle():
    # no excursion: the body is straight, the tail tip on the axis at the fin's notch
    fish = Fish(excursion=0.0, fin="lunate", bend=0.55, duration=1.0, bouts=((0.0, 1.0, 2.0),))
    true = truth(fish)
    tip = (1 - FIN + 0.55 * FIN) * fish.length
    assert true["bending_point_fraction"] == pytest.approx(0.55 * fish.length / tip, abs=1e-9)
    assert true["undulation_angle_deg"] == pytest.approx(0.0, abs=1e-9)


def test_the_tail_angle_follows_the_drawn_excursion_law():
    # the peduncle's excursion is A xi^p; a small one: the angle's peak to peak is that of the chord
    # from the bending point to the tip, 2 atan(excursion at the tip / its distance)
    fish = Fish(excursion=0.02, power=2.0, waves=0.0, fin="square", bend=0.5, duration=1.0, bouts=((0.0, 1.0, 2.0),))
    points, tangent = centre_line(fish, 1.0, math.pi / 2)
    _, _, tip = body_outline(fish, points, tangent)
    chord = tip - np.array([-0.5 * fish.length, 0.0])
    assert truth(fish)["undulation_angle_deg"] == pytest.approx(2 * math.degrees(math.atan2(chord[1], -chord[0])),
                                                                rel=1e-3)
    xi = ((1 - FIN) - 0.5) / 0.5
    assert points[-1, 1] == pytest.approx(0.02 * fish.length * xi ** 2, rel=1e-9)


def test_the_draws_hold_what_the_issue_asks(tmp_path):
    # at least 12 held-out clips, 25-500 frames a second, tails bending from 35-75 %, stiff and
    # flexible bodies, head-fixed ones; a clip is written as JPEG frames or an MPEG-4 file
    fishes = list(ACCEPTANCE.values())
    assert len(fishes) >= 12 and {25.0, 30.0, 500.0} <= {f.fps for f in fishes}
    assert min(f.bend for f in fishes) == 0.35 and max(f.bend for f in fishes) == 0.75
    assert any(f.head_fixed for f in fishes) and {f.seed for f in fishes}.isdisjoint(f.seed for f in DEVELOPMENT.values())
    fish = replace(ACCEPTANCE["carp 55 %, p 2, lunate, 30 fps, 1.3 Hz"], duration=0.2, bouts=((0.0, 0.2, 1.3),))
    folder = draw(fish, tmp_path / "jpeg")
    frames = sorted((tmp_path / "jpeg").glob("*.jpg"))
    assert folder == str(tmp_path / "jpeg") and len(frames) == 6
    image = cv2.imread(str(frames[0]), cv2.IMREAD_GRAYSCALE)
    assert image.shape == (480, 640) and image.min() < 0.7 * np.median(image)      # a dark fish on the bottom
    # the second held-out draw: from its seed by its rules alone, every kind of body, seeds apart
    second = list(SECOND.values())
    assert len(second) >= 12 and min(f.fps for f in second) == 25.0 and max(f.fps for f in second) == 500.0
    assert min(f.bend for f in second) == 0.35 and max(f.bend for f in second) == 0.75
    assert {n.split()[0] for n in SECOND} == {"flexible", "medium", "stiff"} and drawn_set(36003) == SECOND
    seeds = [f.seed for f in fishes + list(DEVELOPMENT.values())]
    assert {f.seed for f in second}.isdisjoint(seeds) and all(f.fps >= 8 * b[2] for f in second for b in f.bouts)
    # the third: by the same rules, its fins dealt (a trailing edge on three in four), a quarter
    # head-fixed, 30 % MPEG-4
    third = list(THIRD.values())
    assert len(third) == 16 and drawn_set(36004, count=16, dealt=True) == THIRD
    assert min(f.fps for f in third) == 25.0 and max(f.fps for f in third) == 500.0
    assert min(f.bend for f in third) == 0.35 and max(f.bend for f in third) == 0.75
    assert sorted(f.fin for f in third) == sorted(["lunate", "emarginate", "square", "pointed"] * 4)
    assert sum(f.head_fixed for f in third) == 4 and sum(f.codec == "mp4" for f in third) == 5
    assert {f.seed for f in third}.isdisjoint(seeds + [f.seed for f in second])
    # the fourth and fifth: the third's rules, each clip's seed its own
    later = [f.seed for draw_ in (FOURTH, FIFTH) for f in draw_.values()]
    assert len(set(later)) == 32 and set(later).isdisjoint(seeds + [f.seed for f in second + third])
    video = draw(replace(fish, codec="mp4"), tmp_path / "mp4")
    capture = cv2.VideoCapture(video)
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 6


def test_the_first_frames_of_a_clip_shorter_than_the_background_window(tmp_path):
    # 1.1 s at 500 frames/s, a bout from the first frame (the development draw's larva): the
    # background was sampled every 10 s / 25 frames, 3 frames of this clip, the fish in two of them
    # where it started, and the first bout's tail came out in pieces, 19.4 Hz for 24
    fish = DEVELOPMENT["larva 36 %, p 1.2, pointed, 500 fps, 2 bouts"]
    report = analyze(draw(fish, tmp_path / "clip"), tmp_path / "analysis", fps=fish.fps)
    assert report["frames_with_fish"] == report["frames"] and report["frames_without_fish"] == ""
    found = [b["tail_beat_frequency_hz"] for b in report["bouts"]]
    assert len(found) == 2 and all(abs(f - t) <= 0.03 * t for f, t in zip(found, truth(fish)["bout_frequencies_hz"]))
    # the first frames are in the first bout, as the rest of it: it starts with the clip (measured 0.0 s)
    assert report["bouts"][0]["start_s"] <= 0.5 / fish.bouts[0][2]


def test_a_wide_notched_fin_held_still_keeps_its_tail_tip_on_the_notch(tmp_path):
    # the second draw's head-fixed 60 fps clip, an emarginate fin 0.28 L across and a small excursion:
    # the tail tip in one lobe or the other from frame to frame (from the drawn tip: 14.6 px in the
    # median frame, 23 px in the 90th percentile), the tail's signal flipped at the frame rate and its
    # bout came out at 18.5 or 30 Hz. On the fin's line of symmetry: 0.59 px, 1.20 px (3 frames of 52
    # 14-26 px off, where the midline hooks back through a lobe: despiked)
    fish = SECOND["medium 53 %, emarginate, 60 fps, 1 bout(s), head-fixed"]
    source = draw(fish, tmp_path / "clip")
    result = track(open_footage(source, fish.fps), None, Settings())
    found = {i: tail_tip(line, result.masks[i]).points[-1] for i, line in enumerate(orient(result.lines)) if line}
    off = np.linalg.norm(np.array(list(found.values())) - drawn_tips(fish)[list(found)], axis=1)
    assert len(off) == len(drawn_tips(fish)) and np.median(off) <= 0.75 and np.percentile(off, 90) <= 1.5
    report, true = analyze(source, tmp_path / "analysis", fps=fish.fps), truth(fish)
    assert report["reliable"] and [b["counted"] for b in report["bouts"]] == [True]
    assert report["bouts"][0]["tail_beat_frequency_hz"] == pytest.approx(true["frequency_hz"], rel=0.03)
    assert abs(report["bending_point_fraction"] - true["bending_point_fraction"]) <= 0.05
    assert abs(report["undulation_angle_deg"] - true["undulation_angle_deg"]) <= 4.0


# Three chosen-on clips end to end, a flexible, a medium and a stiff body (issue 36's bounds:
# frequency 3 %, bending point 0.05 of the length, angle 4 deg). Measured (2026-12-22): bending
# points 0.398 (0.391), 0.455 (0.447), 0.811 (0.806); angles -0.9, +1.8, +1.5 deg.
END_TO_END = [DEVELOPMENT["flexible 40 %, p 1.3, pointed, 100 fps, head-fixed"],
              ACCEPTANCE["medium 45 %, p 1.5, emarginate, 120 fps"], ACCEPTANCE["stiff 75 %, p 1.6, lunate, 60 fps"]]


@pytest.mark.slow
@pytest.mark.parametrize("fish", END_TO_END, ids=["flexible 40 %", "medium 45 %", "stiff 75 %"])
def test_independent_fish_end_to_end_within_the_issues_bounds(fish, tmp_path):
    report, true = analyze(draw(fish, tmp_path / "clip"), tmp_path / "analysis", fps=fish.fps), truth(fish)
    assert report["reliable"] and report["bending_point_model"] == "stiff front"
    found = [b["tail_beat_frequency_hz"] for b in report["bouts"]]
    assert len(found) == len(fish.bouts)
    assert all(abs(f - t) <= 0.03 * t for f, t in zip(found, true["bout_frequencies_hz"]))
    assert abs(report["bending_point_fraction"] - true["bending_point_fraction"]) <= 0.05
    assert report["bending_point_uncertainty"] < 0.05
    assert abs(report["undulation_angle_deg"] - true["undulation_angle_deg"]) <= 4.0


def test_bare_frames_have_no_say_in_whether_the_fish_is_dark():
    # a dark fish in a third of the samples, a bare bottom in the rest (the fish gone, or not yet
    # there): a bare frame's darkest and brightest pixels are equally near its median grey
    bare = np.ones((60, 80), np.float32)
    fish = bare.copy()
    fish[20:30, 20:60] = 0.5
    assert fish_is_dark(np.stack([fish, bare, bare, fish, bare, bare, bare]))
    assert not fish_is_dark(np.stack([2.0 - fish, bare, bare, 2.0 - fish, bare, bare, bare]))
