"""The fish designer: a local web page to shape the fish, run its co-simulation and
watch it swim (`orchestrator gui`). design.py holds the controls and checks, jobs.py
and runner.py the runs, app.py the web server, static/ the page."""
