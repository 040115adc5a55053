"""The designer's cases: kind 1, its reads of files outside its workspace (/api/load,
the files endpoint, scenario names), and kind 7, its processes (cancelled and ended
runs reaped, its runs stopped with it).
"""
from __future__ import annotations

import signal

from .designer import gui_cancel, gui_request, gui_shutdown, gui_tmp_clean, no_orphans, no_zombies, refused_by_the_gui
from .files import TARGETS
from .lab import Case
from .setups import scenario_text


def kind1_gui() -> list[Case]:
    """The designer's /api/load and files endpoints, asked for files outside its workspace."""
    cases = []
    for label, (path, made) in TARGETS.items():
        if "{d}" in path:
            continue
        for key, mode in (("waypoints", 5), ("fmu.current", 3)):
            text = scenario_text(f"# {key} = {path}", mode=mode)
            checks = (refused_by_the_gui, gui_tmp_clean) if key == "waypoints" else (gui_tmp_clean,)
            cases.append(Case(1, f"gui /api/load: {key} = {label}", driver=gui_request("POST", "/api/load",
                              {"text": text}), expect=frozenset({0}), checks=checks))
    for name in ("..%2f..%2f..%2fetc%2fpasswd", "%2e%2e", "..%2fjob.json", "%2fetc%2fpasswd", "....%2f%2fetc%2fpasswd"):
        cases.append(Case(1, f"gui files/{name}", driver=gui_request("GET", f"/api/runs/nonexistent/files/{name}"),
                          expect=frozenset({0}), checks=(refused_by_the_gui,)))
    for name in ("../../etc/passwd", "/etc/passwd", "{secret}"):
        cases.append(Case(1, f"gui scenario name {name}", driver=gui_request("POST", "/api/validate",
                          {"values": {}, "scenario": name}), expect=frozenset({0}), checks=(refused_by_the_gui,)))
    return cases


def kind7_gui() -> list[Case]:
    """Cancelled and ended runs of the designer are reaped; stopping it stops its runs."""
    checks = (no_zombies,)
    return [Case(7, "a cancelled run, no request after", driver=gui_cancel(), expect=frozenset({0}), checks=checks),
            Case(7, "a run cancelled after 1 s", driver=gui_cancel(delay=1.0), expect=frozenset({0}), checks=checks),
            Case(7, "a run cancelled at once", driver=gui_cancel(wait_running=False), expect=frozenset({0}),
                 checks=checks),
            Case(7, "two runs, the second queued, both cancelled", driver=gui_cancel(runs=2), expect=frozenset({0}),
                 checks=checks),
            Case(7, "a run that ended by itself", driver=gui_cancel(stop_time=1, cancel=False), expect=frozenset({0}),
                 checks=checks, timeout=60),
            Case(7, "the designer stopped by SIGTERM with a run going", driver=gui_shutdown(signal.SIGTERM),
                 expect=frozenset({0}), checks=(no_orphans,)),
            Case(7, "the designer stopped by SIGINT with a run going", driver=gui_shutdown(signal.SIGINT),
                 expect=frozenset({0}), checks=(no_orphans,))]
