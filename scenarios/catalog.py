"""Any scenario, planar or spatial: what ``scenarios.load`` and its siblings dispatch on.

A scenario file is spatial when its ``[robot]`` table has a ``kind`` (``urdf`` or ``dh``,
``scenarios.spatial.config``), planar otherwise (``scenarios.config``). This module is the
one place that knows both kinds, so neither kind's module imports the other's.
"""

from __future__ import annotations

from pathlib import Path

from . import config as planar
from .model import ScenarioModel
from .spatial import config as spatial
from .toml_files import parse_toml


def load(name_or_path: str | Path) -> ScenarioModel:
    """A shipped scenario by name, or any scenario file by path, validated.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped name (``names()``) or the path of a scenario TOML file.

    Returns
    -------
    Scenario or SpatialScenario
        Frozen, in SI units (m, rad, s); the file's mm and degrees are converted here.

    Raises
    ------
    ScenarioError
        For any malformed or out-of-range input, naming the file, the key and the value.
    """
    path = planar.resolve(name_or_path)
    if spatial.is_spatial(path):
        return spatial.load_spatial(path)
    return planar.load(path)


def from_text(text: str, source: str | Path = "(text)") -> ScenarioModel:
    """A scenario of either kind from the text of a scenario file (no ``base``), validated
    like ``load``; ``source`` is what errors and ``Scenario.source`` name as the file."""
    path = Path(source)
    if spatial.kind_of(parse_toml(text, path)):
        return spatial.from_data(path, parse_toml(text, path))
    return planar.from_text(text, source)


def content_sha256(name_or_path: str | Path) -> str:
    """``scenarios.config.content_sha256`` of a scenario of either kind: its settings over
    its whole ``base`` chain and its rule file."""
    path = planar.resolve(name_or_path)
    check = spatial.check_keys if spatial.is_spatial(path) else None
    return planar.content_sha256(path, check=check)


def names() -> list[str]:
    """Names of the shipped scenarios (files in scenarios/data/ other than rule tables)."""
    return planar.names()


def spatial_names() -> list[str]:
    """The shipped spatial scenarios (robot.kind urdf or dh; ``scenarios.spatial``), the
    literature's cases (``literature_names``) apart."""
    own = [n for n in names() if n not in set(literature_names())]
    return [n for n in own if spatial.is_spatial(planar.DATA_DIR / f"{n}.toml")]


def planar_names() -> list[str]:
    """The shipped planar scenarios (the paper's arm and its generalisations), the
    literature's cases (``literature_names``) apart."""
    shown = set(spatial_names()) | set(literature_names())
    return [n for n in names() if n not in shown]


def literature_names() -> list[str]:
    """The literature's published test cases, planar and spatial
    (scenarios/data/literature/, each file citing its paper)."""
    return planar.literature_names()
