"""bench.results.meta: the constraints record of meta.json and its line in the report."""

from __future__ import annotations

from importlib import metadata
from types import SimpleNamespace

from bench.results import meta
from bench.report.tables import environment_bullets


def test_constraints_record_names_every_version_that_differs(tmp_path):
    numpy = metadata.version("numpy")
    pins = tmp_path / "constraints.txt"
    pins.write_text(
        "# a comment\n"
        f"numpy=={numpy}\n"
        "SciPy==0.0.1  # old on purpose\n"
        "not-a-real-distribution==1.0\n"
    )
    rec = meta.constraints_record(pins)
    assert rec["file"] == "constraints.txt" and rec["sha256"] == meta.sha256(pins)
    assert rec["differs"] == {
        "not-a-real-distribution": ["1.0", "not installed"],
        "scipy": ["0.0.1", metadata.version("scipy")],
    }


def test_no_constraints_file_is_recorded_as_none(tmp_path):
    rec = meta.constraints_record(tmp_path / "absent.txt")
    assert rec == {"file": None, "sha256": None, "differs": {}}


def test_the_report_says_whether_versions_were_the_tested_ones():
    def line(constraints):
        res = SimpleNamespace(meta={"constraints": constraints} if constraints else {})
        return [i for i in environment_bullets(res).items if "package versions" in i][0]

    assert "not checked" in line(None)
    assert "as constraints.txt" in line({"file": "constraints.txt", "sha256": "ab", "differs": {}})
    differs = {"file": "constraints.txt", "sha256": "ab", "differs": {"numpy": ["2.4", "2.5"]}}
    assert "1 differ" in line(differs) and "numpy 2.5 (pinned 2.4)" in line(differs)
