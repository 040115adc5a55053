"""Video-analysis benchmark: `python benchmarks/video.py [--seconds 30]`.

Simulates the turning circle (so that the fish stays in view), renders a 640x480,
25 fps top-view video of its steady turn (noise, texture and a lighting drift) and times `orchestrator analyze-video` on it in a fresh
process (start-up included), against the video's own duration. Prints the numbers and
with --record writes benchmarks/video_results.json. Measured, never asserted.
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks.common import report  # noqa: E402
from orchestrator.cli import main as orchestrator  # noqa: E402
from orchestrator.video.render import Look, render_video  # noqa: E402


def run(seconds: float) -> dict:
    work = Path(tempfile.mkdtemp(prefix="robofish_video_bench_"))
    assert orchestrator(["run", "turning_circle", "--stop-time", str(seconds + 12), "--out", str(work / "run"),
                         "--quiet", "--no-plots"]) == 0
    start = time.perf_counter()
    video, truth = render_video(work / "run", work / "footage.mp4",
                                Look(noise=5, texture=10, lighting_drift=0.15), 12.0, seconds)
    render_s = time.perf_counter() - start
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "analyze-video", str(video), "--out",
                    str(work / "analysis"), "--scale", str(truth["scale_px_per_m"])], check=True,
                   capture_output=True)
    analyze_s = time.perf_counter() - start
    kinematics = json.loads((work / "analysis" / "kinematics.json").read_text())
    return {"video_s": kinematics["duration_s"], "frames": kinematics["frames"], "size_px": kinematics["frame_size_px"],
            "render_wall_s": render_s, "analyze_wall_s": analyze_s,
            "analysis_speed_x_real_time": kinematics["duration_s"] / analyze_s,
            "analysis_ms_per_frame": 1000 * analyze_s / kinematics["frames"],
            "measured_frequency_hz": kinematics["tail_beat_frequency_hz"],
            "measured_undulation_angle_deg": kinematics["undulation_angle_deg"],
            "true_undulation_angle_deg": truth["undulation_angle_deg"],
            "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="video length [s] (default 30)")
    parser.add_argument("--record", action="store_true", help="write benchmarks/video_results.json (tracked)")
    args = parser.parse_args()
    result = run(args.seconds)
    report(result, HERE / "video_results.json", args.record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
