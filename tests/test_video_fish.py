"""Video analysis of fish the robot is not (issue 20): synthetic footage of bodies that
bend from 30-75 % of their length, rounded, truncate and forked fins, 60-150 px fish, swim bouts
between still periods, head-fixed preparations, 30-500 frames a second. The truth comes
from the geometry (orchestrator.video.synthetic), not from the images."""
from __future__ import annotations

import itertools
import math
import json

import cv2
import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.errors import UserError
from orchestrator.video.analyze import analyze
from orchestrator.video.bouts import find_bouts
from orchestrator.video.frames import prefetched
from orchestrator.video.kinematics import (FrameMeasure, beat_envelope, beat_phasors, cross_sections,
                                          smooth_bending_point)
from orchestrator.video.midline import Midline, tail_tip
from orchestrator.video.render import Look, write_video
from orchestrator.video.segment import Blob
from orchestrator.video.synthetic import FIN, Swimmer, centre_line, frames, outline, tip_arc, truth

pytestmark = pytest.mark.slow

CASES = {
    "tail at 45 %, rounded, 70 px, two bouts, 60 fps": Swimmer(
        tail_start=0.45, fin="rounded", length=70, bouts=((0.5, 2.0), (3.0, 4.5)), duration=5.5,
        look=Look(fps=60, width=480, height=320)),
    "tail at 30 %, truncate, 150 px, head-fixed, 120 fps": Swimmer(
        tail_start=0.3, fin="truncate", length=150, head_fixed=True, bouts=((0.5, 1.8), (2.5, 3.8)),
        look=Look(fps=120, width=320, height=240, noise=3)),
    "larva: tail at 30 %, 60 px, 25 Hz bouts, 500 fps": Swimmer(
        tail_start=0.3, length=60, frequency=25, amplitude=60, fin="rounded", width=0.12,
        bouts=((0.2, 0.45), (0.8, 1.05)), duration=1.3, speed=3, look=Look(fps=500, width=320, height=240, noise=3)),
    "tail at 75 %, forked, 120 px, steady, 30 fps": Swimmer(
        tail_start=0.75, fin="forked", length=120, frequency=2.0, amplitude=60, duration=5,
        look=Look(fps=30, noise=4, texture=8)),
}

ANGLE_TOLERANCE = 3.0      # deg, the issue's bound: measured errors -1.3 to +1.9 deg (issue 36's fitted bending point)
PIVOT_TOLERANCE = 0.03     # of the length: measured -0.015 to +0.009 (0.000-0.002 before issue 36)
# The tail bending from 75 % into a forked fin was the known limit until the fork's apex, the slices'
# gate and the bending point over four slice grids: 72.6 deg against 68.4 (bending point 0.814 against
# 0.819), 81.0 with the envelope from the mask rather than the core, 74.6 before the half contrast.


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """analysed(name) -> (video, its analysis) of CASES[name], made once."""
    cache = {}

    def make(name):
        if name not in cache:
            fish, folder = CASES[name], tmp_path_factory.mktemp("clip")
            video = folder / "clip.mp4"
            write_video(video, frames(fish), fish.look.fps, (fish.look.width, fish.look.height))
            cache[name] = video, analyze(str(video), folder / "analysis")
        return cache[name]
    return make


@pytest.mark.parametrize("name", list(CASES))
def test_recovers_frequency_angle_bouts_and_bending_point(analysed, name):
    fish = CASES[name]
    true = truth(fish)
    _, report = analysed(name)
    print(f"{name}: {report['tail_beat_frequency_hz']:.3f} Hz ({true['tail_beat_frequency_hz']}), "
          f"{report['undulation_angle_deg']:.1f} deg ({true['undulation_angle_deg']:.1f}), bending point "
          f"{report['bending_point_fraction']:.3f} ({true['pivot_fraction']:.3f}), recoil pivot "
          f"{report['recoil_pivot_fraction']} ({0.3 * fish.length / true['length_px']:.3f}), {report['preparation']}")
    assert report["reliable"]
    assert abs(report["tail_beat_frequency_hz"] - fish.frequency) <= 0.03 * fish.frequency
    assert abs(report["undulation_angle_deg"] - true["undulation_angle_deg"]) <= ANGLE_TOLERANCE
    assert abs(report["bending_point_fraction"] - true["pivot_fraction"]) <= PIVOT_TOLERANCE
    assert report["frames_with_fish"] == true["frames"]          # the still frames too
    assert report["preparation"] == ("head-fixed" if fish.head_fixed else "free-swimming")
    assert (report["swimming_speed_px_s"] is None) == fish.head_fixed
    if fish.head_fixed:
        assert report["recoil_pivot_fraction"] is None
    else:       # the synthetic body yaws about 0.3 L
        assert abs(report["recoil_pivot_fraction"] - 0.3 * fish.length / true["length_px"]) <= PIVOT_TOLERANCE
    assert len(report["bouts"]) == len(true["bouts"])
    for found, real in zip(report["bouts"], true["bouts"]):
        period = 1.0 / fish.frequency
        assert abs(found["start_s"] - real["start_s"]) <= period and abs(found["end_s"] - real["end_s"]) <= period
        assert found["counted"] and abs(found["tail_beat_frequency_hz"] - fish.frequency) <= 0.03 * fish.frequency


def test_scale_puts_every_length_in_metres(analysed, tmp_path):
    video, _ = analysed("tail at 45 %, rounded, 70 px, two bouts, 60 fps")
    out = tmp_path / "analysis"
    assert main(["analyze-video", str(video), "--out", str(out), "--scale", "700"]) == 0
    report = json.loads((out / "kinematics.json").read_text())
    assert report["body_length_m"] == pytest.approx(report["body_length_px"] / 700)
    assert report["tail_amplitude_m"] == pytest.approx(report["tail_amplitude_px"] / 700)
    assert report["swimming_speed_m_s"] == pytest.approx(report["swimming_speed_px_s"] / 700)
    assert all(b["tail_amplitude_m"] == pytest.approx(b["tail_amplitude_px"] / 700) for b in report["bouts"])
    assert report["body_length_m"] == pytest.approx(70 / 700, rel=0.05)


def test_pivot_fraction_overrides_the_bending_point(analysed, tmp_path):
    video, found = analysed("tail at 75 %, forked, 120 px, steady, 30 fps")
    assert main(["analyze-video", str(video), "--out", str(tmp_path / "b"), "--pivot-fraction", "0.5"]) == 0
    given = json.loads((tmp_path / "b" / "kinematics.json").read_text())
    assert given["settings"]["pivot_fraction"] == 0.5 and found["settings"]["pivot_fraction"] > 0.7
    # measured from further forward the tail tip sweeps a smaller angle
    assert given["undulation_angle_deg"] < found["undulation_angle_deg"] - 5


def test_a_fish_partly_out_of_view_is_counted_but_not_measured(tmp_path, capsys):
    # 5 s at a length a second: the 140 px fish swims in through one edge of the 640 px frame and
    # out through the other (measured with those frames: bending point 0.445, 31.8 deg against 64.7)
    fish = Swimmer(tail_start=0.7, fin="rounded", length=140, frequency=2, duration=5,
                   look=Look(fps=60, noise=4, texture=8))
    video, out = tmp_path / "clip.mp4", tmp_path / "analysis"
    write_video(video, frames(fish), fish.look.fps, (fish.look.width, fish.look.height))
    assert main(["analyze-video", str(video), "--out", str(out)]) == 0
    report, true = json.loads((out / "kinematics.json").read_text()), truth(fish)
    assert report["frames_with_fish"] == true["frames"] and report["frames_without_fish"] == ""
    assert not report["frames_at_edge_measured"]
    first, *_, last = report["frames_at_edge"].split(", ")
    assert first.startswith("0-") and last.endswith(f"-{true['frames'] - 1}")
    assert report["frames_measured"] < true["frames"] - 40
    assert "reaches the frame's edge in frames 0-" in capsys.readouterr().err
    assert abs(report["bending_point_fraction"] - true["pivot_fraction"]) <= PIVOT_TOLERANCE
    assert abs(report["undulation_angle_deg"] - true["undulation_angle_deg"]) <= ANGLE_TOLERANCE


def test_a_fish_at_the_edge_in_every_frame_is_measured_all_the_same(analysed, tmp_path):
    # a clip cropped tightly round a head-fixed fish: the crop cuts 2 px off its snout in every frame
    video, _ = analysed("tail at 30 %, truncate, 150 px, head-fixed, 120 fps")
    report = analyze(str(video), tmp_path / "analysis", roi=(0, 0, 158, 240))
    assert report["frames_at_edge"] == f"0-{report['frames'] - 1}" and report["frames_at_edge_measured"]
    assert report["frames_with_fish"] == report["frames_measured"] == report["frames"]
    assert report["preparation"] == "head-fixed" and abs(report["tail_beat_frequency_hz"] - 3.0) <= 0.03 * 3.0


def test_too_few_frames_a_cycle_gives_no_headline(tmp_path):
    fish = Swimmer(frequency=9.0, tail_start=0.5, fin="rounded", duration=3, look=Look(fps=30))   # 3.3 frames a beat
    video = tmp_path / "clip.mp4"
    write_video(video, frames(fish), fish.look.fps, (fish.look.width, fish.look.height))
    report = analyze(str(video), tmp_path / "analysis")
    assert not report["reliable"] and report["tail_beat_frequency_hz"] is None
    assert any("frames a cycle" in limit for limit in report["limits"])


@pytest.mark.parametrize("fin", ["truncate", "forked"])
def test_synthetic_fin_is_drawn_where_its_truth_puts_the_tail_tip(fin):
    # the trailing edge's centre (truncate) or the fork (forked) is the centre line's point at the
    # tail tip's arc length: a tail that bends only from 75 % turns its fin fast (it was drawn along
    # the tangent averaged over the last body segment, up to 13 deg off)
    fish = Swimmer(tail_start=0.75, fin=fin, length=150, amplitude=60)
    for t in np.linspace(0.0, 1.0, 7):
        s, points = centre_line(fish, t)
        tip = np.array([np.interp(tip_arc(fish), s, points[:, k]) for k in (0, 1)])
        shape = outline(fish, t)
        root = int(np.sum(s <= (1 - FIN) * fish.length))       # the fin's outline follows the flank
        drawn = shape[root:root + 2].mean(axis=0) if fin == "truncate" else shape[root + 1]
        assert drawn == pytest.approx(tip, abs=1e-9)


def _exact_lateral(fish: Swimmer, arc: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The centre line's lateral position [px] at fractions `arc` of the length, frames at times t."""
    return np.array([np.interp(arc * fish.length, *(lambda s, p: (s, p[:, 1]))(*centre_line(fish, tt, 201)))
                     for tt in t])


def test_bending_point_and_bouts_on_exact_signals():
    fish, arc, t = Swimmer(tail_start=0.45), np.linspace(0.0, 1.0, 41), np.arange(0, 2, 0.01)
    envelope = beat_envelope(*beat_phasors(_exact_lateral(fish, arc, t), t, [(0, len(t), fish.frequency)]))
    onset = smooth_bending_point(envelope, arc)        # measured 0.4625
    assert onset.model == "stiff front" and onset.fraction == pytest.approx(0.45, abs=0.02)
    t = np.arange(0, 6, 0.01)
    beating = ((t > 1) & (t < 2.5)) | ((t > 4) & (t < 5))
    signal = np.where(beating, 10 * np.sin(2 * np.pi * 4 * t), 0.0) + np.random.default_rng(1).normal(0, 0.2, len(t))
    spans = find_bouts(signal, 4.0, 100.0)
    assert [(round(a / 100, 1), round(b / 100, 1)) for a, b in spans] == [(1.0, 2.5), (4.0, 5.0)]
    assert find_bouts(10 * np.sin(2 * np.pi * 4 * t), 4.0, 100.0) == [(0, len(t))]


# What the head's frame still holds of a stiff front besides the tail (issue 36): a rigid hull's
# sub-pixel wobble (0.9 px a frame, off the beat, the 30 fps carp), a slow drift of its
# axis, and the whole body's recoil at the beat as the axis's error growing along it (0.3 px at
# the tip). Measured on the exact 45 % fish: 0.4725, 0.4625, 0.4675 (0.4625 without; an in-phase
# sideways sway of 0.5 px, which a head axis fitted to the front does not leave, gives 0.49).
DISTURBANCES = {
    "hull wobble": lambda arc, t, rng: rng.normal(0.0, 0.9, (len(t), len(arc))),
    "axis drift": lambda arc, t, rng: 0.7 * np.sin(2 * np.pi * 0.37 * t)[:, None] * (1 + arc[None, :]),
    "recoil": lambda arc, t, rng: 0.3 * arc[None, :] * np.sin(2 * np.pi * 3.0 * t + 1.0)[:, None],
}


@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_the_hulls_wobble_and_the_recoil_do_not_move_the_bending_point(name):
    fish, arc, t = Swimmer(tail_start=0.45, frequency=3.0), np.linspace(0.0, 1.0, 41), np.arange(0, 2, 0.01)
    lateral = _exact_lateral(fish, arc, t) + DISTURBANCES[name](arc, t, np.random.default_rng(3))
    onset = smooth_bending_point(beat_envelope(*beat_phasors(lateral, t, [(0, len(t), fish.frequency)])), arc)
    assert onset.model == "stiff front" and abs(onset.fraction - 0.45) <= 0.03


def test_a_body_bending_from_the_snout_is_a_whole_body_wave():
    arc, t = np.linspace(0.0, 1.0, 41), np.arange(0, 2, 0.01)
    wave = 20 * arc[None, :] ** 1.5 * np.sin(2 * np.pi * 3 * t[:, None] - 2 * arc[None, :])
    onset = smooth_bending_point(beat_envelope(*beat_phasors(wave, t, [(0, len(t), 3.0)])), arc)
    assert onset.model == "whole-body wave" and onset.fraction == 0.0 and onset.power == pytest.approx(1.5, abs=0.1)
    # through 0.2 px of noise a frame the criterion picks the wave or (its margin 0.1-9) a stiff
    # front of at most 0.0125 L (five draws)
    for seed in range(5):
        noisy = wave + np.random.default_rng(seed).normal(0, 0.2, wave.shape)
        assert smooth_bending_point(beat_envelope(*beat_phasors(noisy, t, [(0, len(t), 3.0)])), arc).fraction <= 0.03


def test_a_tail_that_only_narrows_keeps_its_midlines_end():
    """A bar 6 or 2 px wide ending at x = 40 px, blurred: no peduncle with a fin behind
    it, so the midline keeps its end (on the core's outline, as a robot's or a larva's)."""
    x = np.arange(60.0)
    profile = 0.5 * (1 - np.vectorize(math.erf)((x - 40.0) / (1.2 * math.sqrt(2))))
    kernel = np.exp(-0.5 * (np.arange(-4, 5) / 1.2) ** 2)
    for width in (6, 2):
        across = np.zeros(20)
        across[10 - width // 2:10 - width // 2 + width] = 1.0
        shade = np.outer(np.convolve(across, kernel / kernel.sum(), "same"), profile)
        shade = np.clip(255 * shade / shade.max(), 0, 255).astype(np.uint8)
        blob = Blob(0, 0, (shade > 0).astype(np.uint8), (shade > 0.3 * 255).astype(np.uint8), shade)
        line = Midline(np.column_stack([np.linspace(10.0, 40.63, 21), np.full(21, 10.0)]), np.full(21, 6.0))
        found = tail_tip(line, blob)
        assert np.array_equal(found.points, line.points) and found.fin_root is None


def _drawn(inside, shape: tuple[int, int] = (60, 100), sub: int = 8, blur: float = 1.0) -> Blob:
    """The shape `inside(x, y)` (pixel coordinates, centres at whole numbers) drawn at `sub`
    times the resolution, averaged down and blurred (sigma `blur` px); its core at 30 %."""
    ys, xs = np.mgrid[0:shape[0] * sub, 0:shape[1] * sub]
    fine = inside((xs + 0.5) / sub - 0.5, (ys + 0.5) / sub - 0.5).astype(float)
    image = cv2.GaussianBlur(cv2.resize(fine, shape[::-1], interpolation=cv2.INTER_AREA), (0, 0), blur)
    shade = np.clip(255 * image / image.max(), 0, 255).astype(np.uint8)
    return Blob(0, 0, (shade > 0).astype(np.uint8), (shade > 0.3 * 255).astype(np.uint8), shade)


def _fish(fin, turn: float = 0.0):
    """inside(x, y) of a fish along y = 30 px from x = 5 px: its body 12 px wide tapering
    to a 4 px peduncle at x = 60 px, where a fin (`fin(u, v)` in the fin's frame: u back
    from the root, v across) starts, turned by `turn` deg."""
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))

    def inside(x, y):
        half = np.interp(x, [5.0, 10.0, 30.0, 60.0], [2.0, 6.0, 6.0, 2.0])
        body = (x >= 5) & (x <= 60) & (np.abs(y - 30) <= half)
        u, v = (x - 60) * c + (y - 30) * s, -(x - 60) * s + (y - 30) * c
        return body | ((u >= 0) & fin(u, v))
    return inside


def _lunate(u, v):
    """A crescent 28 px across: its notch's apex on the axis 9 px behind the root, its
    lobes' tips 20 px behind it."""
    edge = 9.0 + 11.0 * (np.abs(v) / 14.0) ** 1.5          # the trailing edge, back from the root
    return (np.abs(v) <= 2.0 + 12.0 * np.clip(u / 14.0, 0, 1)) & (u <= edge)


def _into(end: tuple[float, float], bend_from: float = 50.0) -> Midline:
    """A midline along y = 30 px from x = 5 px that runs off from x = `bend_from` to `end`."""
    x = np.linspace(5.0, end[0], 21)
    y = 30.0 + np.clip((x - bend_from) / (end[0] - bend_from), 0, 1) * (end[1] - 30.0)
    return Midline(np.column_stack([x, y]), np.interp(x, [5.0, 30.0, 60.0, 80.0], [4.0, 12.0, 4.0, 8.0]))


@pytest.mark.parametrize("turn", [0.0, 25.0])
def test_the_tail_tip_of_a_lunate_fin_is_its_notchs_apex(turn):
    """A lunate fin straight on or turned 25 deg: a midline that has run into either of its
    lobes (the skeleton's end, the one or the other from frame to frame) ends within half a
    pixel of the notch's apex, its fin starting at the peduncle."""
    blob = _drawn(_fish(_lunate, turn))
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    apex = np.array([60.0 + 9.0 * c, 30.0 + 9.0 * s])
    for lobe in (1.0, -1.0):
        found = tail_tip(_into((60.0 + 16.0 * c - 10.0 * lobe * s, 30.0 + 16.0 * s + 10.0 * lobe * c)), blob)
        assert np.linalg.norm(found.points[-1] - apex) <= 0.5
        assert found.fin_root * found.length == pytest.approx(55.0, abs=5.0)


def test_the_tail_tip_of_a_square_fin_is_its_edges_middle():
    """A square fin 16 px long: a midline meeting its trailing edge 5 px off the middle
    ends in the middle."""
    blob = _drawn(_fish(lambda u, v: (u <= 16.0) & (np.abs(v) <= 2.0 + 6.0 * np.clip(u / 8.0, 0, 1))))
    for side in (-5.0, 5.0):
        assert tail_tip(_into((76.5, 30.0 + side)), blob).points[-1] == pytest.approx([76.0, 30.0], abs=0.5)


def test_the_slices_leave_out_a_turned_fins_lobe_beside_the_body():
    """A straight body along the head's axis with a lobe 5 px to one side of its last
    slices: with the midline the slices' centres stay on the body's line."""
    body = np.array([[x, y] for x in range(0, 60) for y in (-1.0, 0.0, 1.0)])
    lobe = np.array([[x, y] for x in range(48, 56) for y in (5.0, 6.0, 7.0)])
    m = FrameMeasure(math.pi, 0.0, 0.0, np.zeros(21), np.zeros(2), np.zeros(2), 0.0)  # facing -x, centre at 0
    line = Midline(np.column_stack([np.linspace(0, 59, 21), np.zeros(21)]), np.full(21, 3.0))
    pixels = np.vstack([body, lobe])
    ungated, gated = (cross_sections(pixels, m, 0.0, 59.0, 30, given)[0] for given in (None, line))
    assert np.nanmax(np.abs(ungated)) > 2.0
    assert np.nanmax(np.abs(gated)) == pytest.approx(0.0, abs=1e-9)


def test_read_ahead_keeps_order_hands_on_errors_and_stops():
    assert list(prefetched(iter(range(100)), depth=3)) == list(range(100))

    def failing():
        yield 1
        raise UserError("frame_0001.png: not a readable image")
    with pytest.raises(UserError, match="not a readable image"):
        list(prefetched(failing()))
    closed = []

    def endless():
        try:
            yield from itertools.count()
        finally:
            closed.append(True)
    for i in prefetched(endless(), depth=2):
        if i == 5:
            break
    assert closed == [True]
