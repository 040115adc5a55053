"""The designer's web server (FastAPI, served by uvicorn): the page, its JSON API and
the runs' files.

    GET  /                      the page            GET /api/spec     controls, presets, scenarios
    POST /api/validate          errors by control   POST /api/outline  top and side view of a design
    POST /api/runs              start a run         GET  /api/runs/ID  its state (progress, metrics, files)
    POST /api/runs/ID/cancel    end it              GET  /api/runs/ID/animation   the 3D frames
    GET  /api/runs/ID/files/F   a file of the run   POST /api/scenario  the design as a scenario file
    POST /api/load              a scenario file's text -> the design's values
    GET  /vendor/plotly.js      plotly.js from the plotly package (no network needed)

Requests pass the Host, Origin and size checks of gui/access.py first; runs beyond the
limits of gui/jobs.py are refused with 429. The server reads files only inside its
workspace: the scenarios folder and its runs folder. A scenario text sent to /api/load
may name waypoint or FMU files only there (orchestrator.scenario.inputs), and a run's
file is a regular file directly inside that run's folder.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from fastapi import FastAPI, HTTPException
from fastapi.responses import FileResponse, HTMLResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel

from ..errors import UserError
from . import design as model
from .access import AccessGuard, allowed_hosts
from .jobs import Busy, Jobs

STATIC = Path(__file__).parent / "static"


class Design(BaseModel):
    values: dict[str, float | str]
    scenario: str = "forward"


class Loaded(BaseModel):
    text: str


def create_app(scenario_dir: Path, fmu_dir: Path, runs_dir: Path, host: str = "127.0.0.1", port: int = 8765,
               allow_hosts: list[str] = (), max_running: int | None = None):
    """The designer's ASGI app for a server bound to `host`:`port` (the Host names it
    answers to: access.allowed_hosts, plus `allow_hosts`), at most `max_running` runs
    at once (jobs.Jobs)."""
    app = FastAPI(title="RoboFish fish designer")
    jobs = Jobs(runs_dir, max_running=max_running)
    names = model.scenarios(scenario_dir)
    workspace = (Path(scenario_dir), Path(runs_dir))

    def scenario_path(name: str) -> Path:
        if name not in names:
            raise HTTPException(422, f"unknown scenario '{name}'; scenarios: {', '.join(names)}")
        return Path(scenario_dir) / f"{name}.csv"

    _design_routes(app, names, scenario_path, workspace)
    _run_routes(app, jobs, fmu_dir, scenario_path)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.router.on_shutdown.append(jobs.shutdown)
    app.state.jobs = jobs
    return AccessGuard(app, allowed_hosts(host, port, list(allow_hosts)))


def _design_routes(app: FastAPI, names: list[str], scenario_path, workspace: tuple[Path, ...]) -> None:
    """The page, plotly.js, and the design's spec, checks, outline, saving and loading
    (a loaded text's named files inside `workspace` only)."""
    @app.get("/", response_class=HTMLResponse)
    def page() -> str:
        return (STATIC / "index.html").read_text()

    @app.get("/vendor/plotly.js")
    def plotly() -> Response:
        from plotly.offline import get_plotlyjs
        return Response(get_plotlyjs(), media_type="application/javascript",
                        headers={"Cache-Control": "max-age=86400"})

    @app.get("/api/spec")
    def spec() -> dict:
        return {**model.spec(), "scenarios": names}

    @app.post("/api/validate")
    def validate(body: Design) -> dict:
        return {"errors": model.validate(body.values, scenario_path(body.scenario))}

    @app.post("/api/outline")
    def outline(body: Design) -> dict:
        errors = model.validate(body.values)
        return {"errors": errors, "outline": None if errors else model.outline(body.values)}

    @app.post("/api/scenario", response_class=PlainTextResponse)
    def save(body: Design) -> str:
        errors = model.validate(body.values)
        if errors:
            raise HTTPException(422, {"errors": errors})
        return model.scenario_text(body.values, scenario_path(body.scenario))

    @app.post("/api/load")
    def load(body: Loaded) -> dict:
        with tempfile.TemporaryDirectory(prefix="robofish_gui_") as tmp:
            path = Path(tmp) / "design.csv"
            path.write_text(body.text)
            try:
                values = model.design_from_scenario(path, workspace)
            except UserError as error:
                raise HTTPException(422, str(error).replace(str(path), "the file")) from None
        return {"values": values}


def _run_routes(app: FastAPI, jobs: Jobs, fmu_dir: Path, scenario_path) -> None:
    """Starting a run, its state, cancelling it, its animation and files."""
    def job(run_id: str):
        found = jobs.get(run_id)
        if found is None:
            raise HTTPException(404, f"no run {run_id}")
        return found

    @app.post("/api/runs")
    def start(body: Design) -> dict:
        path = scenario_path(body.scenario)
        errors = model.validate(body.values, path)
        if errors:
            raise HTTPException(422, {"errors": errors})
        parameters = {k: [v.value, v.unit, v.origin] for k, v in model.parameters(body.values).items()}
        try:
            started = jobs.start({"scenario": str(path), "parameters": parameters, "fmu_dir": str(fmu_dir),
                                  "stop_time": float(body.values.get("stop_time", model.BY_ID["stop_time"].default))})
        except Busy as error:
            raise HTTPException(429, str(error)) from None
        return {"id": started.id}

    @app.get("/api/runs/{run_id}")
    def state(run_id: str) -> dict:
        return job(run_id).state()

    @app.post("/api/runs/{run_id}/cancel")
    def cancel(run_id: str) -> dict:
        job(run_id)
        return {"cancelled": jobs.cancel(run_id)}

    @app.get("/api/runs/{run_id}/animation")
    def animation(run_id: str) -> FileResponse:
        path = job(run_id).folder / "animation.json"
        if not path.exists():
            raise HTTPException(409, "the run has no animation (yet)")
        return FileResponse(path, media_type="application/json")

    @app.get("/api/runs/{run_id}/files/{name}")
    def files(run_id: str, name: str) -> FileResponse:
        folder = job(run_id).folder.resolve()
        path = (folder / name).resolve()                 # a symlink or '..' leading out is not the run's
        if path.parent != folder or not path.is_file():
            raise HTTPException(404, f"no file {name} in run {run_id}")
        return FileResponse(path, filename=name if path.suffix == ".csv" else None)
