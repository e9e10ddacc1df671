"""docs/parameters.md is generated from the declarations: it must match them (GIVEN / WHEN / THEN)."""
from __future__ import annotations

from pathlib import Path

from autopilot.vehicle.parameters import all_params, markdown

DOC_PATH = Path(__file__).resolve().parents[3] / "docs" / "parameters.md"


def test_the_parameter_document_is_not_stale():
    # GIVEN the declarations WHEN the document is generated THEN it equals the committed file
    assert DOC_PATH.read_text() == markdown(), "docs/parameters.md is stale: run `python scripts/gen_param_docs.py`"


def test_every_parameter_is_in_the_document():
    text = DOC_PATH.read_text()
    assert all(f"| `{d.name}` |" in text for d in all_params())
