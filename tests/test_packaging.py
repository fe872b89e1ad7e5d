"""The wheel (``pip install .``, not the editable install) holds every file the packages
read at run time: each file under ``bench/``, ``solvers/`` and ``scenarios/`` (their data
files at any depth, ``py.typed``, the modules), computed from the source tree.

The wheel is built from a copy of ``pyproject.toml`` and the three packages, so a stale
``build/`` folder of the checkout cannot supply a file the rules miss. It is built offline
with the environment's setuptools (``--no-build-isolation``) where that setuptools can
write a wheel (70.1 or later, the test extra's floor, or with the ``wheel`` package), else
in pip's isolated build environment (from the package index).
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("bench", "solvers", "scenarios")


def package_files(root: Path) -> set[str]:
    """Every file below the packages of ``root`` (``/``-separated, relative to ``root``),
    bytecode caches excepted."""
    return {
        p.relative_to(root).as_posix()
        for pkg in PACKAGES
        for p in (root / pkg).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }


def _setuptools_writes_wheels() -> bool:
    if importlib.util.find_spec("wheel") is not None:
        return True
    try:
        version = metadata.version("setuptools")
    except metadata.PackageNotFoundError:
        return False
    major, minor = (int(x) for x in re.findall(r"\d+", version)[:2])
    return (major, minor) >= (70, 1)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    shutil.copy2(REPO / "pyproject.toml", src / "pyproject.toml")
    for pkg in PACKAGES:
        shutil.copytree(REPO / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    dist = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist)]
    if _setuptools_writes_wheels():
        cmd.append("--no-build-isolation")
    proc = subprocess.run(
        cmd + [str(src)], capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL
    )
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}"
    (whl,) = dist.glob("*.whl")
    return whl


def test_the_wheel_holds_every_file_of_the_packages(wheel):
    expected = package_files(REPO)
    data = {f for f in expected if not f.endswith(".py")}
    # the data files read at run time are there to be checked (TOML files at several depths)
    assert {"bench/plan/suites.toml", "scenarios/data/case_i.toml"} <= data
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = sorted(expected - names)
    assert not missing, f"{wheel.name} lacks {len(missing)} file(s) of the packages: {missing}"
