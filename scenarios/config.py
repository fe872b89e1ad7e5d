"""Scenario files: load, convert units (mm, deg -> m, rad) and validate.

A scenario file is TOML (see ``scenarios/data/case_i.toml``, every key commented). A file
may start from another with ``base = "NAME"`` (a shipped name or a path relative to the
file) and override sections; tables merge key by key, ``obstacles`` is replaced whole, and
so is ``[path]`` when it names another ``kind`` (each kind has its own keys,
``PATH_KEYS``; the kinds are in ``scenarios/paths.py``).
Every problem is reported as ``ScenarioError`` naming the file, the key and the value.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, cast

import numpy as np

from .errors import ScenarioError
from .formulation import TABLE_KEYS as FORMULATION_KEYS
from .formulation import FormulationSettings, from_table, parse_variant
from .fuzzy import load_rules
from .geometry import Circle, link_clearances
from .kinematics import PlanarArm
from .maxima import (
    G_MIN_FLOOR,
    MAX_BASE_DEPTH,
    MAX_LINKS,
    MAX_MAGNITUDE,
    MAX_OBSTACLES,
    MAX_STEPS,
    MAX_WAYPOINTS,
)
from .model import ScenarioModel
from .paths import KINDS as PATH_KINDS
from .paths import ArcPath, LinePath, PolylinePath, sample
from .paths import Path as DesiredPath
from .step_problem import Limits
from .toml_files import dump_toml, parse_toml, read_bytes, read_toml, real_path
from .weighting import POLICIES, WeightingSettings

DATA_DIR = Path(__file__).with_name("data")
#: the published test cases of the redundancy-resolution literature (shipped, by name)
LITERATURE_DIR = DATA_DIR / "literature"
FALLBACKS = ("least_squares", "brake")  # see scenarios/loop.py
ANGLE_CONVENTIONS = ("relative", "absolute")  # [kinematics] angles (scenarios/kinematics.py)

# the documented maxima a scenario file may ask for (scenarios/maxima.py)
#: range of control.equality_unit_mm: the length unit of the QP rows (1 mm in the paper)
EQUALITY_UNIT_MM = (1e-3, 1e3)
#: a scenario's name: it names results parts, figures and report sections
#: (no spaces: a name is also a figure's file name, and Markdown links break on spaces)
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+=-]{0,63}")

# Every key a scenario may hold: section -> {key: kind}. kind: "num", "str", "list" (of
# numbers), "points" (a list of [x, y] pairs), "table-list" for obstacles.
SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "description": "str", "base": "str", "obstacles": "table-list"},
    "robot": {
        "link_lengths_mm": "list",
        "joint_min_deg": "list",
        "joint_max_deg": "list",
        "max_velocity_deg_s": "list",
        "max_acceleration_deg_s2": "list",
    },
    "initial": {"q_deg": "list"},
    # optional (docs/MODEL.md gap 1): the planar arm's kinematic conventions;
    # absent, angles are relative and the base is at the origin (every shipped case)
    "kinematics": {"angles": "str", "base_mm": "list"},
    "path": {  # scenarios/paths.py: which keys each kind takes (PATH_KEYS)
        "kind": "str",
        "velocity_mm_s": "list",
        "duration_s": "num",
        "start": "str",
        "start_mm": "list",
        "centre_mm": "list",
        "radius_mm": "num",
        "start_angle_deg": "num",
        "angular_speed_deg_s": "num",
        "waypoints_mm": "points",
        "speed_mm_s": "num",
    },
    "control": {
        "step_s": "num",
        "differential_motion_deg": "num",
        "accept_tolerance": "num",
        "equality_unit_mm": "num",
        "max_correction_mm": "num",
        "fallback": "str",
    },
    "weighting": {
        "policy": "str",
        "d_min_mm": "num",
        "G_min": "num",
        "Y_max": "num",
        "dexterity_floor": "num",
        "rules": "str",
    },
    # scenarios/formulation.py: how obstacle avoidance and tracking are posed
    "formulation": FORMULATION_KEYS,
}
OBSTACLE_KEYS = {"centre_mm": "list", "radius_mm": "num"}
#: [path] keys each kind takes beyond kind and duration_s ("start" is optional for arc and
#: polyline: start = "end_effector" derives the arc's radius and start angle, or prepends
#: the end effector to the way-points)
PATH_KEYS = {
    "line": {"velocity_mm_s", "start", "start_mm"},
    "arc": {"centre_mm", "radius_mm", "start_angle_deg", "angular_speed_deg_s", "start"},
    "circle": {"centre_mm", "radius_mm", "start_angle_deg", "angular_speed_deg_s", "start"},
    "polyline": {"waypoints_mm", "speed_mm_s", "start"},
}
#: the top-level tables of a rule file (scenarios.fuzzy.load_rules)
RULE_TABLES = frozenset({"input", "output", "rules", "description", "name"})


@dataclass(frozen=True, eq=False)
class Control:
    dt: float  # s, control step
    delta: float  # rad, the differential joint motion (u multiplies it)
    accept_tolerance: float  # an answer with residuals above this (QP units) is not applied
    row_unit: float = 1e-3  # m: the length unit of the QP's equality rows A, b
    max_correction: float = 5e-4  # m: most tracking error corrected in one step
    fallback: str = "least_squares"  # what is applied when a solver's answer is refused

    def steps(self, duration: float) -> int:
        return int(round(duration / self.dt))


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    description: str
    arm: PlanarArm
    limits: Limits
    q0: np.ndarray  # rad, (n,)
    path: DesiredPath
    obstacles: tuple[Circle, ...]
    control: Control
    weighting: WeightingSettings
    source: str  # the file it was loaded from
    formulation: FormulationSettings = FormulationSettings()
    text: str = ""  # the scenario as one self-contained file (``to_text``); loads back to it

    @property
    def steps(self) -> int:
        return self.control.steps(self.path.duration)


def names() -> list[str]:
    """Names of the shipped scenarios (files in scenarios/data/ other than rule tables, and
    the literature's cases in scenarios/data/literature/)."""
    own = [p.stem for p in DATA_DIR.glob("*.toml") if not p.stem.startswith("fuzzy_")]
    return sorted(own + literature_names())


def literature_names() -> list[str]:
    """Names of the literature's published test cases (scenarios/data/literature/)."""
    return sorted(p.stem for p in LITERATURE_DIR.glob("*.toml"))


def _shipped_file(name: str | Path) -> Path:
    """Where a shipped scenario of that name lives (scenarios/data/, else its literature
    folder); the first when neither has it."""
    own = DATA_DIR / f"{name}.toml"
    lit = LITERATURE_DIR / f"{name}.toml"
    return lit if not own.exists() and lit.exists() else own


def resolve(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """A shipped name, or a path: relative to ``relative_to`` (the file that names it) when
    given, never to the current folder; a path named from a file must end in ``.toml``."""
    p = Path(name_or_path)
    shipped = _shipped_file(name_or_path)
    is_shipped = bool(NAME_PATTERN.fullmatch(str(name_or_path))) and shipped.exists()
    if relative_to is not None:
        if p.suffix == ".toml":
            return p if p.is_absolute() else relative_to / p
    elif p.suffix == ".toml" or (p.exists() and not is_shipped):
        return p
    if is_shipped:
        return shipped
    raise ScenarioError(
        name_or_path,
        "(name)",
        str(name_or_path),
        f"a shipped scenario ({', '.join(names())}) or a .toml path",
    )


def read_data(path: Path, seen: tuple[Path, ...] = (), check: Any = None) -> dict[str, Any]:
    """Merged data of ``path`` over its ``base`` chain, each file's keys checked by
    ``check(path, data)`` (the planar schema by default; spatial files pass their own)."""
    check = check or _check_keys
    here = real_path(path)
    if here in seen:
        raise ScenarioError(path, "base", str(path), "no cycle of base files")
    if len(seen) >= MAX_BASE_DEPTH:
        raise ScenarioError(path, "base", str(path), f"a chain of at most {MAX_BASE_DEPTH} files")
    data = read_toml(path)
    if seen:  # a base file: must be a scenario file; its contents are never echoed
        try:
            check(path, data)
        except ScenarioError:
            raise ScenarioError(
                seen[-1], "base", str(path), "a scenario file (this one holds other keys)"
            ) from None
    else:
        check(path, data)
    if "base" not in data:
        return data
    parent = read_data(resolve(data["base"], path.parent), seen + (here,), check)
    # the name is the file's own: an inheriting file without one is named after its file
    parent = {k: v for k, v in parent.items() if k != "name"}
    merged: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in parent.items()}
    for key, value in data.items():
        if key == "base":
            continue
        old = merged.get(key)
        same_kind = key != "path" or (
            isinstance(old, dict) and value.get("kind") in (None, old.get("kind"))
        )
        if isinstance(value, dict) and isinstance(old, dict) and same_kind:
            merged[key].update(value)
        else:
            merged[key] = value
    return merged


def content_sha256(
    name_or_path: str | Path, check: Callable[[Path, dict[str, Any]], None] | None = None
) -> str:
    """SHA-256 of a scenario as it resolves: its settings merged over its whole ``base``
    chain, and the rule file it uses. Two files that load the same scenario hash alike; a
    change in any file of the chain changes it (the file's own hash misses a changed base).

    ``check`` checks the merged data's keys (a spatial file's, ``scenarios.catalog``);
    None: the planar schema's.

    Raises
    ------
    ScenarioError
        As ``load`` does, for a file that cannot be read.
    """
    import hashlib
    import json

    path = resolve(name_or_path)
    data = read_data(path, check=check)
    data.pop("name", None)  # identity is the content, the name is compared apart
    rules = data.get("weighting", {}).get("rules")
    digest = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode())
    if isinstance(rules, str):
        shipped = DATA_DIR / f"fuzzy_{rules}.toml"
        rp = shipped if shipped.exists() else resolve(rules, path.parent)
        try:
            digest.update(read_bytes(rp))
        except ScenarioError:
            digest.update(b"(rules unreadable)")
    return digest.hexdigest()


def check_schema_keys(
    path: Path,
    data: dict[str, Any],
    schema: dict[str, dict[str, str]],
    kind_check: Callable[[Path, str, Any, str], None],
) -> None:
    """Refuse unknown keys and values of the wrong kind in merged file data (file, key,
    value): ``schema`` maps each table to its ``{key: kind}`` and ``""`` to the top-level
    keys' kinds; ``kind_check(path, key, value, kind)`` checks one value (``check_kind``
    or a file kind's extension of it)."""
    for key, value in data.items():
        if key in schema and key:
            if not isinstance(value, dict):
                raise ScenarioError(path, key, value, "a table")
            for sub, sval in value.items():
                kind = schema[key].get(sub)
                if kind is None:
                    raise ScenarioError(
                        path, f"{key}.{sub}", sval, f"one of the keys {sorted(schema[key])}"
                    )
                kind_check(path, f"{key}.{sub}", sval, kind)
        elif key in schema[""]:
            kind_check(path, key, value, schema[""][key])
        else:
            raise ScenarioError(
                path,
                key,
                value,
                f"a known key ({', '.join(sorted(set(schema) - {''} | set(schema[''])))})",
            )


def _check_keys(path: Path, data: dict[str, Any]) -> None:
    check_schema_keys(path, data, SCHEMA, check_kind)


def check_kind(path: Path, key: str, value: Any, kind: str) -> None:
    """Refuse ``value`` unless it is of ``kind`` (``num``, ``str``, ``list``, ``points``,
    ``table-list`` of obstacles; the ``SCHEMA`` kinds), naming file, key and value."""

    def finite(v: Any) -> bool:
        # compared, not converted: a 400-digit TOML integer must not overflow a float
        return (
            isinstance(v, (int, float))
            and not isinstance(v, bool)
            and -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE
        )

    if kind == "num" and not finite(value):
        raise ScenarioError(path, key, value, f"a finite number of magnitude <= {MAX_MAGNITUDE:g}")
    if kind == "str" and not isinstance(value, str):
        raise ScenarioError(path, key, value, "a string")
    if kind == "list" and not (
        isinstance(value, list)
        and 0 < len(value) <= 4 * MAX_LINKS
        and all(finite(v) for v in value)
    ):
        raise ScenarioError(
            path,
            key,
            value,
            f"a non-empty list (at most {4 * MAX_LINKS}) of finite numbers of magnitude "
            f"<= {MAX_MAGNITUDE:g}",
        )
    if kind == "points" and not (
        isinstance(value, list)
        and 0 < len(value) <= MAX_WAYPOINTS
        and all(isinstance(p, list) and len(p) == 2 and all(finite(v) for v in p) for p in value)
    ):
        raise ScenarioError(
            path,
            key,
            value,
            f"a non-empty list (at most {MAX_WAYPOINTS}) of [x, y] pairs of finite numbers",
        )
    if kind == "table-list":
        if not isinstance(value, list) or not all(isinstance(o, dict) for o in value):
            raise ScenarioError(path, key, value, "a list of [[obstacles]] tables")
        if len(value) > MAX_OBSTACLES:
            raise ScenarioError(
                path, key, f"{len(value)} obstacles", f"at most {MAX_OBSTACLES} obstacles"
            )
        for i, obs in enumerate(value):
            for sub, sval in obs.items():
                if sub not in OBSTACLE_KEYS:
                    raise ScenarioError(
                        path, f"obstacles[{i}].{sub}", sval, f"one of {sorted(OBSTACLE_KEYS)}"
                    )
                check_kind(path, f"obstacles[{i}].{sub}", sval, OBSTACLE_KEYS[sub])
            for sub in OBSTACLE_KEYS:
                if sub not in obs:
                    raise ScenarioError(
                        path, f"obstacles[{i}].{sub}", "missing", "centre_mm and radius_mm"
                    )


def need(path: Path, data: dict[str, Any], section: str, key: str) -> Any:
    if section not in data or key not in data[section]:
        raise ScenarioError(
            path, f"{section}.{key}", "missing", "a value (see scenarios/data/case_i.toml)"
        )
    return data[section][key]


def _path(path: Path, data: dict[str, Any], arm: PlanarArm, q0: np.ndarray) -> DesiredPath:
    """The [path] table as a ``scenarios.paths`` path (SI units), validated."""
    mm, deg = 1e-3, math.pi / 180.0
    kind = need(path, data, "path", "kind")
    if kind not in PATH_KINDS:
        raise ScenarioError(path, "path.kind", kind, f"one of {list(PATH_KINDS)}")
    p_data = data["path"]
    for key, value in p_data.items():
        if key not in PATH_KEYS[kind] | {"kind", "duration_s"}:
            raise ScenarioError(
                path, f"path.{key}", value, f"a key of a {kind} path {sorted(PATH_KEYS[kind])}"
            )

    def num(key: str, positive: bool = False) -> float:
        v = float(need(path, data, "path", key))
        if positive and v <= 0:
            raise ScenarioError(path, f"path.{key}", v, "a value > 0")
        return v

    def pair(key: str) -> np.ndarray:
        v = np.array(need(path, data, "path", key), dtype=float)
        if v.shape != (2,):
            raise ScenarioError(path, f"path.{key}", p_data[key], "two numbers [x, y]")
        return v * mm

    def from_end_effector() -> bool:
        if "start" not in p_data:
            return False
        if p_data["start"] != "end_effector":
            raise ScenarioError(path, "path.start", p_data["start"], '"end_effector"')
        return True

    duration = num("duration_s", positive=True)
    ee = arm.forward(q0)
    if kind == "line":
        velocity = pair("velocity_mm_s")
        if not np.any(velocity):
            raise ScenarioError(path, "path.velocity_mm_s", p_data["velocity_mm_s"], "not both 0")
        if ("start" in p_data) == ("start_mm" in p_data):
            raise ScenarioError(
                path,
                "path.start",
                p_data.get("start", p_data.get("start_mm")),
                'exactly one of start = "end_effector" or start_mm = [x, y]',
            )
        return LinePath(ee if from_end_effector() else pair("start_mm"), velocity, duration)
    if kind in ("arc", "circle"):
        centre = pair("centre_mm")
        omega = num("angular_speed_deg_s") * deg
        if omega == 0:
            raise ScenarioError(path, "path.angular_speed_deg_s", 0.0, "a value other than 0")
        explicit = {"radius_mm", "start_angle_deg"} & set(p_data)
        if from_end_effector():
            if explicit:
                key = sorted(explicit)[0]
                raise ScenarioError(
                    path, f"path.{key}", p_data[key], 'no value with start = "end_effector"'
                )
            r_vec = ee - centre
            radius, phi0 = float(np.linalg.norm(r_vec)), math.atan2(r_vec[1], r_vec[0])
            if radius <= 0:
                raise ScenarioError(
                    path, "path.centre_mm", p_data["centre_mm"], "a centre away from the start"
                )
        else:
            radius, phi0 = num("radius_mm", positive=True) * mm, num("start_angle_deg") * deg
        return ArcPath(centre, radius, phi0, omega, duration, kind)
    pts = np.array(need(path, data, "path", "waypoints_mm"), dtype=float) * mm
    if from_end_effector():
        pts = np.vstack([ee[None, :], pts])
    if len(pts) < 2:
        raise ScenarioError(
            path, "path.waypoints_mm", p_data["waypoints_mm"], "at least 2 points (start included)"
        )
    if (np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 0).any():
        raise ScenarioError(
            path, "path.waypoints_mm", p_data["waypoints_mm"], "no two consecutive points equal"
        )
    return PolylinePath(pts, num("speed_mm_s", positive=True) * mm, duration)


def load(name_or_path: str | Path) -> Scenario:
    """Load a shipped planar scenario by name, or any planar scenario file by path,
    validated (``scenarios.load`` loads either kind).

    Parameters
    ----------
    name_or_path : str or Path
        A shipped name (``scenarios.names()``) or the path of a scenario TOML file.

    Returns
    -------
    Scenario
        Frozen, in SI units (m, rad, s); the file's mm and degrees are converted here.

    Raises
    ------
    ScenarioError
        For any malformed or out-of-range input, naming the file, the key and the value.
    """
    path = resolve(name_or_path)
    return _build(path, read_data(path))


def from_text(text: str, source: str | Path = "(text)") -> Scenario:
    """A planar scenario from the text of a scenario file (no ``base``), validated like
    ``load`` (``scenarios.from_text`` reads either kind).

    Parameters
    ----------
    text : str
        TOML text in the scenario-file format (mm, degrees).
    source : str or Path
        What error messages and ``Scenario.source`` name as the file.

    Raises
    ------
    ScenarioError
        As ``load``; also for a ``base`` key (a text stands alone).
    """
    path = Path(source)
    data = parse_toml(text, path)
    _check_keys(path, data)
    if "base" in data:
        raise ScenarioError(path, "base", data["base"], "no base in a scenario text")
    return _build(path, data)


def to_text(data: dict[str, Any]) -> str:
    """The scenario file (TOML, mm and degrees) of merged scenario data, without ``base``."""
    return dump_toml({k: v for k, v in data.items() if k != "base"})


def _build(path: Path, data: dict[str, Any]) -> Scenario:
    """Validate merged file data (mm, degrees) and convert it to a ``Scenario`` (SI)."""

    def vec(section: str, key: str, n: int | None = None, scale: float = 1.0) -> np.ndarray:
        v = np.array(need(path, data, section, key), dtype=float) * scale
        if n is not None and v.shape[0] != n:
            raise ScenarioError(
                path, f"{section}.{key}", data[section][key], f"{n} values, one per joint"
            )
        return v

    mm, deg = 1e-3, math.pi / 180.0
    lengths = vec("robot", "link_lengths_mm", scale=mm)
    if lengths.shape[0] < 2 or (lengths <= 0).any():
        raise ScenarioError(
            path,
            "robot.link_lengths_mm",
            data["robot"]["link_lengths_mm"],
            "at least 2 lengths, each > 0",
        )
    if lengths.shape[0] > MAX_LINKS:
        raise ScenarioError(
            path, "robot.link_lengths_mm", f"{lengths.shape[0]} links", f"at most {MAX_LINKS} links"
        )
    arm = _arm(path, data, tuple(float(length) for length in lengths))
    n = arm.n
    q_min, q_max = vec("robot", "joint_min_deg", n, deg), vec("robot", "joint_max_deg", n, deg)
    if (q_min >= q_max).any():
        raise ScenarioError(
            path, "robot.joint_min_deg", data["robot"]["joint_min_deg"], "each below joint_max_deg"
        )
    v_max = vec("robot", "max_velocity_deg_s", n, deg)
    a_max = vec("robot", "max_acceleration_deg_s2", n, deg)
    for key, v in (("max_velocity_deg_s", v_max), ("max_acceleration_deg_s2", a_max)):
        if (v <= 0).any():
            raise ScenarioError(path, f"robot.{key}", data["robot"][key], "each > 0")
    q0 = vec("initial", "q_deg", n, deg)
    if (q0 < q_min).any() or (q0 > q_max).any():
        raise ScenarioError(
            path, "initial.q_deg", data["initial"]["q_deg"], "inside the joint limits"
        )

    control = control_settings(path, data)
    dt = control.dt
    line = _path(path, data, arm, q0)
    duration = line.duration
    check_steps(path, dt, duration)
    ts = np.linspace(0.0, duration, control.steps(duration) + 1)
    radii = np.linalg.norm(sample(line, ts) - np.asarray(arm.base), axis=1)
    outside = (radii > arm.reach) | (radii < arm.inner_reach)
    if outside.any():
        t_bad = float(ts[np.argmax(outside)])
        raise ScenarioError(
            path,
            "path",
            f"point at t = {t_bad:.3f} s is {radii[np.argmax(outside)] * 1e3:.1f} mm from the base",
            f"a path inside the arm's reach "
            f"[{arm.inner_reach * 1e3:.1f}, {arm.reach * 1e3:.1f}] mm",
        )

    obstacles = []
    for i, obs in enumerate(data.get("obstacles", [])):
        c = np.array(obs["centre_mm"], dtype=float) * mm
        if c.shape[0] != 2:
            raise ScenarioError(
                path, f"obstacles[{i}].centre_mm", obs["centre_mm"], "two numbers [x, y]"
            )
        if obs["radius_mm"] <= 0:
            raise ScenarioError(path, f"obstacles[{i}].radius_mm", obs["radius_mm"], "a value > 0")
        circle = Circle((float(c[0]), float(c[1])), float(obs["radius_mm"]) * mm)
        if math.dist(circle.centre, arm.base) <= circle.radius:
            raise ScenarioError(
                path, f"obstacles[{i}]", obs, "an obstacle that does not enclose the arm's base"
            )
        if link_clearances(arm.joint_positions(q0), (circle,)).min() < 0:
            raise ScenarioError(
                path, f"obstacles[{i}]", obs, "an obstacle clear of the arm's start pose"
            )
        obstacles.append(circle)

    weighting, data = weighting_settings(path, data)
    formulation = from_table(path, data.get("formulation", {}), arm.reach)
    name = data.get("name", path.stem)
    if not NAME_PATTERN.fullmatch(name) or ".." in name:
        raise ScenarioError(
            path,
            "name" if "name" in data else "(file name)",
            name,
            "1-64 letters, digits or _.+=- (starting with a letter or digit, no '..'); "
            'a file whose name is not one sets name = "..."',
        )
    return Scenario(
        name=name,
        description=data.get("description", ""),
        arm=arm,
        limits=Limits(q_min, q_max, v_max, a_max),
        q0=q0,
        path=line,
        obstacles=tuple(obstacles),
        control=control,
        weighting=weighting,
        source=str(path),
        formulation=formulation,
        text=to_text(data),
    )


def check_steps(path: Path, dt: float, duration: float) -> None:
    """Refuse a control step over half the duration (s) or one giving over ``MAX_STEPS``
    steps; the ratio is compared as a float before it is rounded, so a subnormal
    ``step_s`` (duration / step_s = inf) is refused here rather than overflowing later."""
    if dt > duration / 2:
        raise ScenarioError(
            path, "control.step_s", dt, f"at most half of path.duration_s = {duration} (2 steps)"
        )
    ratio = duration / dt
    if not ratio <= MAX_STEPS + 0.5:
        shown = f"{ratio:.3g}" if math.isfinite(ratio) else "more than 1e308"
        raise ScenarioError(
            path,
            "control.step_s",
            dt,
            f"at most {MAX_STEPS} steps over path.duration_s = {duration} (here {shown})",
        )


def _arm(path: Path, data: dict[str, Any], lengths: tuple[float, ...]) -> PlanarArm:
    """The arm under the optional ``[kinematics]`` table: ``angles`` ("relative", the
    default, or "absolute") and ``base_mm`` ([x, y], default the origin)."""
    table = data.get("kinematics", {})
    angles = table.get("angles", "relative")
    if angles not in ANGLE_CONVENTIONS:
        raise ScenarioError(path, "kinematics.angles", angles, f"one of {list(ANGLE_CONVENTIONS)}")
    base = table.get("base_mm", [0.0, 0.0])
    if len(base) != 2:
        raise ScenarioError(path, "kinematics.base_mm", base, "two numbers [x, y]")
    return PlanarArm(
        lengths, absolute=angles == "absolute", base=(float(base[0]) * 1e-3, float(base[1]) * 1e-3)
    )


def merged_data(name_or_path: str | Path) -> dict[str, Any]:
    """A scenario's file data (mm, degrees) merged over its whole ``base`` chain, unvalidated
    beyond its keys: the starting point for a variant written with ``to_text``.

    Raises
    ------
    ScenarioError
        As ``load`` does, for a file that cannot be read.
    """
    path = resolve(name_or_path)
    return {k: v for k, v in read_data(path).items() if k != "base"}


def _positive(path: Path, data: dict[str, Any], section: str, key: str) -> float:
    v = float(need(path, data, section, key))
    if v <= 0:
        raise ScenarioError(path, f"{section}.{key}", v, "a value > 0")
    return v


def control_settings(path: Path, data: dict[str, Any]) -> Control:
    """The ``[control]`` table of merged file data, validated (planar and spatial files)."""
    mm, deg = 1e-3, math.pi / 180.0

    def pos(section: str, key: str) -> float:
        return _positive(path, data, section, key)

    dt = pos("control", "step_s")
    delta = pos("control", "differential_motion_deg") * deg
    accept = pos("control", "accept_tolerance")
    fallback = need(path, data, "control", "fallback")
    if fallback not in FALLBACKS:
        raise ScenarioError(path, "control.fallback", fallback, f"one of {list(FALLBACKS)}")
    control = Control(
        dt,
        delta,
        accept,
        pos("control", "equality_unit_mm") * mm,
        pos("control", "max_correction_mm") * mm,
        fallback,
    )
    unit = float(data["control"]["equality_unit_mm"])
    if not (EQUALITY_UNIT_MM[0] <= unit <= EQUALITY_UNIT_MM[1]):
        raise ScenarioError(
            path,
            "control.equality_unit_mm",
            unit,
            f"a length in [{EQUALITY_UNIT_MM[0]:g}, {EQUALITY_UNIT_MM[1]:g}] mm",
        )
    return control


def weighting_settings(
    path: Path, data: dict[str, Any]
) -> tuple[WeightingSettings, dict[str, Any]]:
    """The ``[weighting]`` table, validated, and the data with a rule file named by its
    absolute path (so the scenario's own text stands alone)."""
    mm = 1e-3

    def pos(section: str, key: str) -> float:
        return _positive(path, data, section, key)

    policy = need(path, data, "weighting", "policy")
    if policy not in POLICIES:
        raise ScenarioError(path, "weighting.policy", policy, f"one of {list(POLICIES)}")
    G_min = pos("weighting", "G_min")
    if not G_MIN_FLOOR <= G_min < 1:
        raise ScenarioError(path, "weighting.G_min", G_min, f"a value in [{G_MIN_FLOOR:g}, 1)")
    floor = pos("weighting", "dexterity_floor")
    if floor > 1:
        raise ScenarioError(path, "weighting.dexterity_floor", floor, "a value in (0, 1]")
    rules_name = need(path, data, "weighting", "rules")
    rules_path = DATA_DIR / f"fuzzy_{rules_name}.toml"
    if not (NAME_PATTERN.fullmatch(rules_name) and rules_path.exists()):
        if not rules_name.endswith(".toml"):
            raise ScenarioError(
                path, "weighting.rules", rules_name, "a shipped rule table name or a .toml path"
            )
        rules_path = resolve(rules_name, path.parent)  # relative to this file only
        if not set(read_toml(rules_path)) <= RULE_TABLES:
            raise ScenarioError(
                path, "weighting.rules", rules_name, f"a rule file (tables {sorted(RULE_TABLES)})"
            )
        # the scenario's own text stands alone: name the rules file by its absolute path
        data = {**data, "weighting": {**data["weighting"], "rules": str(real_path(rules_path))}}
    return WeightingSettings(
        policy=policy,
        d_min=pos("weighting", "d_min_mm") * mm,
        G_min=G_min,
        Y_max=pos("weighting", "Y_max"),
        dexterity_floor=floor,
        rules=load_rules(rules_path),
    ), data


def with_formulation(sc: ScenarioModel, variant: str) -> ScenarioModel:
    """``sc`` (planar or spatial) under formulation ``variant`` (``KIND`` or
    ``KIND+soft``; its constants kept); the name gains ``@variant`` unless the variant is
    the scenario's own."""
    import dataclasses

    kind, tracking = parse_variant(variant, sc.source)
    if (kind, tracking) == (sc.formulation.kind, sc.formulation.tracking):
        return sc
    form = dataclasses.replace(sc.formulation, kind=kind, tracking=tracking)
    name = f"{sc.name}@{variant}"
    text = sc.text
    if text:  # keep the self-contained file true to the variant, so it replays as run
        data = tomllib.loads(text)
        data["name"] = name
        table = data.setdefault("formulation", {})
        table["kind"] = kind
        if tracking == "hard":  # the default: the file of a hard variant reads as before
            table.pop("tracking", None)
        else:
            table["tracking"] = tracking
        text = to_text(data)
    # both kinds are frozen dataclasses (the protocol cannot say so)
    return dataclasses.replace(cast(Any, sc), name=name, formulation=form, text=text)
