"""What the small benchmarks share: printing a result and saving it as JSON."""
from __future__ import annotations

import json
from pathlib import Path


def report(result: dict, path: Path) -> None:
    """Print `result` one key a line (floats to 3 decimals) and write it to `path`."""
    width = max(len(k) for k in result) + 2
    for key, value in result.items():
        print(f"{key:{width}s}{value:.3f}" if isinstance(value, float) else f"{key:{width}s}{value}")
    Path(path).write_text(json.dumps(result, indent=2))
