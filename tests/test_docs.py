"""The documentation a clone carries: docs/model.md up to date with the physics modules'
docstrings it is written from, and every page the README links to present."""
from __future__ import annotations

import re
from pathlib import Path

from scripts.model_doc import PAGE, page

REPO = Path(__file__).resolve().parents[1]


def test_the_model_page_is_written_from_the_physics_docstrings():
    assert PAGE.read_text() == page(), "docs/model.md is stale: run python scripts/model_doc.py"


def test_every_page_the_readme_links_to_exists():
    readme = (REPO / "README.md").read_text()
    links = set(re.findall(r"\]\((docs/[\w.-]+\.md)\)", readme))
    assert len(links) >= 10
    assert not [link for link in sorted(links) if not (REPO / link).exists()]
    assert not re.search(r"\.\./shared|MODEL\.md", readme)      # nothing outside the clone
