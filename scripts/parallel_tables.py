"""Markdown tables whose rows are made side by side, for the scripts that print them."""
from __future__ import annotations

import argparse
import tempfile
from concurrent.futures import ProcessPoolExecutor
from typing import Callable


def print_tables(description: str, sets: Callable[[str], list[tuple[str, list]]], header: str,
                 make_row: Callable[[object], str]) -> None:
    """The script's command line (--jobs), then for each (title, items) of `sets(folder)`
    (`folder` a temporary one, removed at the end): the title, the table's `header` lines
    and a row `make_row(item)` per item, --jobs items made at once, rows in order."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--jobs", type=int, default=2, help="rows made at once")
    jobs = parser.parse_args().jobs
    with tempfile.TemporaryDirectory() as folder, ProcessPoolExecutor(jobs) as pool:
        for title, items in sets(folder):
            print(f"\n{title}:\n\n{header}")
            for row in pool.map(make_row, items):
                print(row, flush=True)
