"""The paper cases give bit-for-bit the answers they gave before the n-link generalisation.

A golden-file test by design: ``data/paper_fingerprints.txt`` holds the digests printed by
``docs/tools/paper_fingerprint.py`` (provenance in that data file); the
model (any n, any number of obstacles, path objects) must reproduce every step's QP,
reference answer and configuration exactly.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

HERE = Path(__file__).parent
TOOL = HERE.parents[1] / "docs" / "tools" / "paper_fingerprint.py"


def _expected() -> dict[str, str]:
    lines = (HERE / "data" / "paper_fingerprints.txt").read_text().splitlines()
    return dict(ln.split() for ln in lines if ln and not ln.startswith("#"))


@pytest.mark.parametrize("name", sorted(_expected()))
def test_paper_case_is_bit_for_bit_unchanged(name):
    spec = importlib.util.spec_from_file_location("paper_fingerprint", TOOL)
    assert spec is not None and spec.loader is not None
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.fingerprint(name) == _expected()[name]
