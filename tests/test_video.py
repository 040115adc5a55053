"""Video analysis: recovery of known kinematics from rendered footage of simulated runs,
the outputs, the scenario it emits, and its errors."""
from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pandas as pd
import pytest

from orchestrator.cli import main
from orchestrator.scenario.files import load_scenario
from orchestrator.video import MIN_LENGTH_PX
from orchestrator.video.analyze import Settings, analyze
from orchestrator.video.kinematics import despike, peak_to_peak, spectral_frequency
from orchestrator.video.render import Look, render_video
from orchestrator.video.segment import fish_mask, repair

pytestmark = pytest.mark.slow

# (frequency [Hz], undulation angle [deg] peak to peak, how the footage looks): tail swings
# of 30 to 80 deg, those of 15 to 40 deg half-angles
CASES = [
    (0.5, 60, {}),
    (0.5, 80, dict(noise=6, texture=12, lighting_drift=0.2)),
    (1.0, 30, dict(noise=4, texture=10)),
    (1.0, 80, dict(noise=8, blur=1.5, texture=15, lighting_drift=0.2)),
    (2.0, 60, dict(noise=6, texture=12)),
    (3.0, 40, dict(noise=4, blur=0.8)),
    (3.0, 80, dict(noise=8, blur=1.0, texture=10)),
]
START = 2.0      # s: after the tail's start-up
ROBOT_JOINT = 2.0 / 3.0     # the default robot's first tail joint [fraction of the length]


def _scenario(path, frequency, angle, stop, parameters=""):
    path.write_text(f"# stop_time = {stop}\n# output_interval = 0.01\n# controller.mode = 3\n# metrics = forward\n"
                    f"{parameters}time [s],controller.frequency [Hz],controller.undulation_angle [deg]\n"
                    f"0,{frequency},{angle}\n")
    return path


@pytest.fixture(scope="module")
def swim_run(fmu_dir, tmp_path_factory):
    """swim_run(frequency, angle) -> run directory of 30 s of forward swimming (cached)."""
    cache = {}

    def run(frequency, angle):
        if (frequency, angle) not in cache:
            d = tmp_path_factory.mktemp(f"swim_{frequency}_{angle}")
            code = main(["run", str(_scenario(d / "swim.csv", frequency, angle, 30)), "--out", str(d / "run"),
                         "--fmu-dir", str(fmu_dir), "--quiet", "--no-plots"])
            assert code == 0
            cache[(frequency, angle)] = d / "run"
        return cache[(frequency, angle)]
    return run


def _duration(run_dir, frequency):
    """Footage long enough for 8 beats and for the fish to travel 3.5 body lengths (the
    background model needs it to move), at most to the run's end."""
    summary = json.loads((run_dir / "summary.json").read_text())
    speed = summary["metrics"]["mean_surge_speed_m_s"]
    return float(np.clip(max(8.0 / frequency, 3.5 * 0.45 / max(speed, 1e-3)), 3.0, 30.0 - START))


@pytest.mark.parametrize("frequency,angle,look", CASES, ids=[f"{f}Hz-{a}deg-{len(k)}effects" for f, a, k in CASES])
def test_analysis_recovers_frequency_and_undulation_angle(swim_run, tmp_path, frequency, angle, look):
    run_dir = swim_run(frequency, angle)
    video, truth = render_video(run_dir, tmp_path / "footage.mp4", Look(**look), START, _duration(run_dir, frequency))
    # the robot's first joint given, as --pivot-fraction does (found as a smooth tail's, the
    # bending point comes out 0.05-0.10 early; found as a jointed tail's: the test below)
    report = analyze(str(video), tmp_path / "analysis", scale=truth["scale_px_per_m"],
                     settings=Settings(pivot_fraction=ROBOT_JOINT))
    print(f"{frequency} Hz {angle} deg {look}: frequency {report['tail_beat_frequency_hz']:.3f} "
          f"(true {truth['tail_beat_frequency_hz']:.3f}), angle {report['undulation_angle_deg']:.2f} "
          f"(true {truth['undulation_angle_deg']:.2f}), fish {truth['fish_length_px']:.0f} px")
    assert truth["tail_beat_frequency_hz"] == pytest.approx(frequency)
    assert abs(report["tail_beat_frequency_hz"] - frequency) <= 0.03 * frequency
    # the 3 deg (was 4.5, with errors of 0-4.1 deg before the midline was found on the fish's
    # core; now 0.1-2.3 deg, the largest at 80 deg through noise, blur and a lighting drift on a 61 px fish)
    assert abs(report["undulation_angle_deg"] - truth["undulation_angle_deg"]) <= 3.0
    assert report["frames_with_fish"] == report["frames"]


# (frequency [Hz], angle [deg], look, hull behind the nose [m], its first joint [fraction of the length]):
# the default robot in one of the looks above (59 px long: its bending point found as a smooth tail's is
# 0.538, the angle 42.6 deg against 58.9) and a shorter hull, whose joint is not where the default's is
JOINTED = [(2.0, 60, dict(noise=6, texture=12), 0.23, 0.30 / 0.45), (1.0, 50, dict(noise=4), 0.18, 0.25 / 0.40)]


@pytest.mark.parametrize("frequency,angle,look,hull,joint", JOINTED, ids=["default robot", "short hull"])
def test_a_jointed_tail_is_measured_from_the_first_joint_found(swim_run, fmu_dir, tmp_path, frequency, angle, look,
                                                              hull, joint):
    if hull == 0.23:
        run_dir = swim_run(frequency, angle)
    else:
        run_dir = tmp_path / "run"
        assert main(["run", str(_scenario(tmp_path / "swim.csv", frequency, angle, 30, f"# *.body_length = {hull}\n")),
                     "--out", str(run_dir), "--fmu-dir", str(fmu_dir), "--quiet", "--no-plots"]) == 0
    video, truth = render_video(run_dir, tmp_path / "footage.mp4", Look(**look), START, _duration(run_dir, frequency))
    report = analyze(str(video), tmp_path / "analysis", settings=Settings(tail="jointed"))
    # measured: bending points 0.668 and 0.640, angles 0.2 and 2.8 deg high (docs/video.md)
    assert abs(report["bending_point_fraction"] - joint) <= 0.03 and report["settings"]["tail"] == "jointed"
    assert abs(report["undulation_angle_deg"] - truth["undulation_angle_deg"]) <= 3.0


def test_outputs_image_sequence_and_emitted_scenario(swim_run, tmp_path, fmu_dir):
    run_dir = swim_run(1.0, 45)
    frames = tmp_path / "frames"
    _, truth = render_video(run_dir, frames, Look(noise=3), START, 8.0)
    assert len(list(frames.glob("*.png"))) == truth["frames"] == 201
    out = tmp_path / "analysis"
    scenario = tmp_path / "from_video.csv"
    code = main(["analyze-video", str(frames / "*.png"), "--fps", "25", "--scale", str(truth["scale_px_per_m"]),
                 "--tail", "jointed", "--out", str(out), "--emit-scenario", str(scenario)])
    assert code == 0
    report = json.loads((out / "kinematics.json").read_text())
    # the bending point is found in the footage at the robot's first joint, and the emitted scenario's
    # undulation angle measured from there: 0.676 and 46.2 deg against 45.1 (found as a smooth tail's,
    # about 0.54 and 32 deg)
    assert abs(report["bending_point_fraction"] - ROBOT_JOINT) <= 0.03
    assert abs(report["undulation_angle_deg"] - truth["undulation_angle_deg"]) <= 3.0
    for key in ("tail_beat_frequency_hz", "undulation_angle_deg", "tail_amplitude_px", "tail_amplitude_m",
                "tail_beat_frequency_uncertainty_hz", "undulation_angle_sem_deg", "body_wavelength_m",
                "swimming_speed_m_s", "body_length_m"):
        assert report[key] is not None and math.isfinite(report[key]), key
    # the fish's real size and tip amplitude, from the run (not the images)
    results = pd.read_csv(run_dir / "results.csv")
    window = results[(results["time [s]"] >= START) & (results["time [s]"] <= START + 8)]
    assert report["body_length_m"] == pytest.approx(0.45, rel=0.05)
    assert report["tail_amplitude_m"] == pytest.approx(np.ptp(window["propulsion.tip_y [m]"]), rel=0.15)
    table = pd.read_csv(out / "midline.csv")
    assert {"time [s]", "tip_lateral [px]", "tail_angle [deg]", "centroid_x [px]", "midline_x_20 [px]"} <= set(table)
    assert len(table) == 201
    for picture in ("tail_signal.png", "spectrum.png", "contact_sheet.png"):
        assert (out / picture).stat().st_size > 10_000
    emitted = load_scenario(scenario)
    assert emitted.series[0].values[0] == pytest.approx(report["tail_beat_frequency_hz"], rel=1e-5)
    assert emitted.series[1].values[0] == pytest.approx(report["undulation_angle_deg"], rel=1e-5)
    assert emitted.parameters["*.body_length"].value == pytest.approx(0.23 * report["body_length_m"] / 0.45, rel=1e-4)
    code = main(["run", str(scenario), "--stop-time", "2", "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "r"),
                 "--quiet", "--no-plots"])
    assert code == 0


def _write(path, frames, fps=25):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, frames[0].shape[::-1], False)
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


def test_unreadable_video_is_one_clear_error(tmp_path, capsys):
    bad = tmp_path / "clip.mp4"
    bad.write_text("not a video")
    assert main(["analyze-video", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"orchestrator: error: {bad}: not a readable video (OpenCV cannot decode it)"


def test_video_without_a_fish_names_the_frames(swim_run, tmp_path, capsys):
    empty = [np.full((120, 160), 170, np.uint8) for _ in range(30)]
    assert main(["analyze-video", str(_write(tmp_path / "empty.mp4", empty))]) == 2
    assert "no fish found in any of its 30 frames" in capsys.readouterr().err
    video, _ = render_video(swim_run(1.0, 45), tmp_path / "fish.mp4", Look(), START, 3.0)
    capture = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, image = capture.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    mixed = frames[:20] + [np.full_like(frames[0], 175)] * 40       # the fish leaves after frame 19
    assert main(["analyze-video", str(_write(tmp_path / "mixed.mp4", mixed))]) == 2
    assert "no fish found in 40 of 60 frames (frames 20-59)" in capsys.readouterr().err


def test_too_short_for_one_tail_beat(swim_run, tmp_path, capsys):
    video, _ = render_video(swim_run(0.5, 60), tmp_path / "short.mp4", Look(), START, 0.6)
    assert main(["analyze-video", str(video)]) == 2
    assert "too few frames for one tail beat" in capsys.readouterr().err


def test_signal_helpers_against_analytic_cases():
    t = np.arange(0, 6, 1 / 25)
    signal = 2.0 * np.sin(2 * math.pi * 1.7 * t + 0.3)
    assert spectral_frequency(signal, 25.0)[0] == pytest.approx(1.7, abs=0.01)
    # 3 Hz filmed at 25 fps: the fitted waveform's peak-to-peak, not the sampled extremes
    cycle = t[t < 1 / 3]
    assert peak_to_peak(cycle, np.sin(2 * math.pi * 3 * cycle + 0.4), 3.0) == pytest.approx(2.0, abs=1e-3)
    spiky = signal.copy()
    spiky[50] += 10.0
    assert np.abs(despike(spiky) - signal).max() < 1.0 and np.array_equal(despike(signal), signal)


def test_the_fish_is_the_blob_that_differs_most_not_the_largest():
    # a broad faint difference (a vignette's darkened corner: 1200 px at 13 % of the grey) beside a
    # slender fish (about 880 px at 30 %): the fish outweighs it though it covers less
    frame = np.full((200, 300), 200.0, dtype=np.float32)
    frame[160:, :40] *= 0.87
    cv2.ellipse(frame, (150, 90), (40, 7), 20.0, 0, 360, 140.0, thickness=-1)
    blob = fish_mask(frame.astype(np.uint8), np.ones((200, 300), dtype=np.float32))
    h, w = blob.crop.shape
    assert blob.x0 < 150 < blob.x0 + w and blob.y0 < 90 < blob.y0 + h
    assert 700 < blob.crop.sum() < 1200


def test_a_still_fish_is_painted_out_but_not_the_dark_patch_of_bottom_beside_it():
    # a head-fixed fish in the background image (normalised grey), its snout against a dark patch of a
    # textured bottom that a low threshold joins to it: the fish goes, the bottom's patch stays as it is
    rng = np.random.default_rng(3)
    texture = cv2.GaussianBlur(rng.normal(size=(240, 320)).astype(np.float32), (0, 0), 6)
    yy, xx = np.mgrid[:240, :320]
    bottom = 1.0 + 0.08 * texture / texture.std() - 0.3 * np.exp(-((xx - 200) ** 2 + (yy - 120) ** 2) / 162.0)
    fish = np.zeros((240, 320), np.float32)
    cv2.ellipse(fish, (150, 120), (40, 8), 0, 0, 360, 0.6, thickness=-1)
    still = (bottom * (1 - cv2.GaussianBlur(fish, (0, 0), 1.0))).astype(np.float32)
    painted = repair(still, still, dark=True)      # the fish never left: the samples all alike
    body = fish > 0.3
    assert np.abs(painted - bottom)[body].max() < 0.2 < np.abs(still - bottom)[body].min()      # texture's sd 0.08
    assert painted[120, 200] == pytest.approx(bottom[120, 200], abs=1e-4)

def _frames_of(video):
    capture = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, image = capture.read()
        if not ok:
            return frames
        frames.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))


def test_bad_inputs_are_refused_before_the_analysis_in_one_line(swim_run, tmp_path, capsys):
    """Issue 19, item 10: mixed image sizes, --out naming a file and --emit-scenario naming
    a folder gave tracebacks (the first two after the whole analysis); --fps -5 and 0."""
    video, _ = render_video(swim_run(1.0, 45), tmp_path / "fish.mp4", Look(), START, 3.0)
    folder = tmp_path / "images"
    folder.mkdir()
    for i, frame in enumerate(_frames_of(video)[:30]):
        cv2.imwrite(str(folder / f"{i:03d}.png"), frame if i != 17 else cv2.resize(frame, (64, 48)))
    cases = [
        (["analyze-video", str(folder), "--fps", "25", "--out", str(tmp_path / "a")],
         f"{folder / '017.png'}: the image is 64x48 px, the sequence's first 640x480 px: every frame must have"),
        (["analyze-video", str(video), "--out", str(video)], f"--out {video}: is a file; name a folder"),
        (["analyze-video", str(video), "--out", str(tmp_path / "b"), "--emit-scenario", str(folder)],
         f"--emit-scenario {folder}: is a folder; name the scenario file"),
        (["analyze-video", str(video), "--fps", "-5"], "--fps must be a positive number of frames a second, got -5"),
        (["analyze-video", str(video), "--fps", "0"], "--fps must be a positive number of frames a second, got 0"),
        (["analyze-video", str(video), "--scale", "inf"], "--scale must be a positive number of px/m, got inf"),
        (["analyze-video", str(video), "--max-pixels", "100000"],
         "frames of 640x480 px (0.3 Mpx) are more than the 0.1 Mpx analysed at once"),
    ]
    for args, message in cases:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (args, err)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_clip_of_one_cycle_is_flagged_and_gives_no_scenario(swim_run, tmp_path, capsys):
    """A 10-frame clip reported 5.5 Hz 'over 1 cycles' (truth 1 Hz) and exited 0."""
    video, _ = render_video(swim_run(1.0, 45), tmp_path / "fish.mp4", Look(), START, 3.0)
    clip = _write(tmp_path / "clip.mp4", _frames_of(video)[:60])    # 2.4 s: one whole beat between upward crossings
    out = tmp_path / "analysis"
    assert main(["analyze-video", str(clip), "--out", str(out), "--pivot-fraction", str(ROBOT_JOINT)]) == 0
    err = capsys.readouterr().err
    assert "warning: not reliable: only 1 whole tail-beat cycle in 60 frames (2.40 s): at least 2 are needed" in err
    report = json.loads((out / "kinematics.json").read_text())
    assert report["reliable"] is False and report["limits"] and report["bouts"][0]["cycles"] == 1
    assert report["tail_beat_frequency_hz"] is None and report["unreliable_estimates"]["tail_beat_frequency_hz"] > 0
    assert main(["analyze-video", str(clip), "--out", str(out), "--emit-scenario", str(tmp_path / "s.csv"),
                 "--pivot-fraction", str(ROBOT_JOINT)]) == 2
    assert "no scenario from" in capsys.readouterr().err and not (tmp_path / "s.csv").exists()


def test_the_default_scale_draws_a_long_runs_fish_large_enough_to_analyse(swim_run, tmp_path):
    """A 30 s run fitted whole into 640x480 drew the fish about 27 px long; analysed it read
    65 deg against a true 42, 'reliable'. The default scale now keeps the fish at least
    75 px long and films it while it crosses the view."""
    run_dir = swim_run(1.0, 42)
    _, truth = render_video(run_dir, tmp_path / "footage.mp4", Look())
    assert truth["fish_length_px"] >= 75.0 - 1e-9 and truth["frames"] >= 100


def test_a_fish_too_small_to_resolve_is_marked_unreliable_with_a_warning(swim_run, tmp_path, capsys):
    """At 60 px/m the 0.45 m fish is 27 px long, its midline under the 40 px the analysis was
    shown to measure: the report says so in its limits, its figures read null, the CLI warns."""
    run_dir = swim_run(1.0, 42)
    video, truth = render_video(run_dir, tmp_path / "small.mp4", Look(scale=60.0), START, 12.0)
    assert truth["fish_length_px"] < MIN_LENGTH_PX          # drawn; its midline is shorter still
    code = main(["analyze-video", str(video), "--out", str(tmp_path / "analysis")])
    report = json.loads((tmp_path / "analysis" / "kinematics.json").read_text())
    assert code == 0 and report["reliable"] is False and report["undulation_angle_deg"] is None
    assert any("px long" in limit for limit in report["limits"])
    assert "warning: not reliable: the fish's midline is" in capsys.readouterr().err


def test_the_contact_sheet_has_a_key_to_its_colours(tmp_path):
    import cv2
    from orchestrator.video import figures
    figures.contact_sheet(tmp_path / "sheet.png", {}, None, {}, {})
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    strip = sheet[-figures.KEY_PX:].reshape(-1, 3)
    colours = {tuple(int(c) for c in pixel) for pixel in strip}
    assert [name for name, colour in figures.KEY if colour not in colours] == []
    assert sheet.shape[0] == 600 + figures.KEY_PX
