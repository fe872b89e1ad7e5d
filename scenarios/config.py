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
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ScenarioError
from .formulation import KINDS as FORMULATION_KINDS
from .formulation import FormulationSettings
from .fuzzy import load_rules
from .geometry import Circle
from .kinematics import PlanarArm
from .paths import KINDS as PATH_KINDS
from .paths import ArcPath, LinePath, PolylinePath, sample
from .paths import Path as DesiredPath
from .step_problem import Limits
from .toml_files import dump_toml, parse_toml, read_toml
from .weighting import POLICIES, WeightingSettings

DATA_DIR = Path(__file__).with_name("data")
FALLBACKS = ("least_squares", "brake")  # see scenarios/simulation.py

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
    # scenarios/formulation.py (issue 12): how obstacle avoidance is posed
    "formulation": {
        "kind": "str",
        "influence_distance_mm": "num",
        "safety_distance_mm": "num",
        "damper_gain_mm_s": "num",
    },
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
    """Names of the shipped scenarios (files in scenarios/data/ other than rule tables)."""
    return sorted(p.stem for p in DATA_DIR.glob("*.toml") if not p.stem.startswith("fuzzy_"))


def _resolve(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_absolute() and relative_to is not None and not p.exists():
            p = relative_to / p
        return p
    shipped = DATA_DIR / f"{name_or_path}.toml"
    if shipped.exists():
        return shipped
    raise ScenarioError(
        name_or_path,
        "(name)",
        str(name_or_path),
        f"a shipped scenario ({', '.join(names())}) or a .toml path",
    )


def _read(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    if path in seen:
        raise ScenarioError(path, "base", str(path), "no cycle of base files")
    data = read_toml(path)
    _check_keys(path, data)
    if "base" not in data:
        return data
    parent = _read(_resolve(data["base"], path.parent), seen + (path,))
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


def _check_keys(path: Path, data: dict[str, Any]) -> None:
    for key, value in data.items():
        if key in SCHEMA and key:
            if not isinstance(value, dict):
                raise ScenarioError(path, key, value, "a table")
            for sub, sval in value.items():
                kind = SCHEMA[key].get(sub)
                if kind is None:
                    raise ScenarioError(
                        path, f"{key}.{sub}", sval, f"one of the keys {sorted(SCHEMA[key])}"
                    )
                _check_kind(path, f"{key}.{sub}", sval, kind)
        elif key in SCHEMA[""]:
            _check_kind(path, key, value, SCHEMA[""][key])
        else:
            raise ScenarioError(
                path,
                key,
                value,
                f"a known key ({', '.join(sorted(set(SCHEMA) - {''} | set(SCHEMA[''])))})",
            )


def _check_kind(path: Path, key: str, value: Any, kind: str) -> None:
    def finite(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if kind == "num" and not finite(value):
        raise ScenarioError(path, key, value, "a finite number")
    if kind == "str" and not isinstance(value, str):
        raise ScenarioError(path, key, value, "a string")
    if kind == "list" and not (isinstance(value, list) and value and all(finite(v) for v in value)):
        raise ScenarioError(path, key, value, "a non-empty list of finite numbers")
    if kind == "points" and not (
        isinstance(value, list)
        and value
        and all(isinstance(p, list) and len(p) == 2 and all(finite(v) for v in p) for p in value)
    ):
        raise ScenarioError(path, key, value, "a non-empty list of [x, y] pairs of finite numbers")
    if kind == "table-list":
        if not isinstance(value, list) or not all(isinstance(o, dict) for o in value):
            raise ScenarioError(path, key, value, "a list of [[obstacles]] tables")
        for i, obs in enumerate(value):
            for sub, sval in obs.items():
                if sub not in OBSTACLE_KEYS:
                    raise ScenarioError(
                        path, f"obstacles[{i}].{sub}", sval, f"one of {sorted(OBSTACLE_KEYS)}"
                    )
                _check_kind(path, f"obstacles[{i}].{sub}", sval, OBSTACLE_KEYS[sub])
            for sub in OBSTACLE_KEYS:
                if sub not in obs:
                    raise ScenarioError(
                        path, f"obstacles[{i}].{sub}", "missing", "centre_mm and radius_mm"
                    )


def _need(path: Path, data: dict[str, Any], section: str, key: str) -> Any:
    if section not in data or key not in data[section]:
        raise ScenarioError(
            path, f"{section}.{key}", "missing", "a value (see scenarios/data/case_i.toml)"
        )
    return data[section][key]


def _path(path: Path, data: dict[str, Any], arm: PlanarArm, q0: np.ndarray) -> DesiredPath:
    """The [path] table as a ``scenarios.paths`` path (SI units), validated."""
    mm, deg = 1e-3, math.pi / 180.0
    kind = _need(path, data, "path", "kind")
    if kind not in PATH_KINDS:
        raise ScenarioError(path, "path.kind", kind, f"one of {list(PATH_KINDS)}")
    p_data = data["path"]
    for key, value in p_data.items():
        if key not in PATH_KEYS[kind] | {"kind", "duration_s"}:
            raise ScenarioError(
                path, f"path.{key}", value, f"a key of a {kind} path {sorted(PATH_KEYS[kind])}"
            )

    def num(key: str, positive: bool = False) -> float:
        v = float(_need(path, data, "path", key))
        if positive and v <= 0:
            raise ScenarioError(path, f"path.{key}", v, "a value > 0")
        return v

    def pair(key: str) -> np.ndarray:
        v = np.array(_need(path, data, "path", key), dtype=float)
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
    pts = np.array(_need(path, data, "path", "waypoints_mm"), dtype=float) * mm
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
    """Load a shipped scenario by name, or any scenario file by path, validated.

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
    path = _resolve(name_or_path)
    return _build(path, _read(path))


def from_text(text: str, source: str | Path = "(text)") -> Scenario:
    """A scenario from the text of a scenario file (no ``base``), validated like ``load``.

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
        v = np.array(_need(path, data, section, key), dtype=float) * scale
        if n is not None and v.shape[0] != n:
            raise ScenarioError(
                path, f"{section}.{key}", data[section][key], f"{n} values, one per joint"
            )
        return v

    def pos(section: str, key: str) -> float:
        v = float(_need(path, data, section, key))
        if v <= 0:
            raise ScenarioError(path, f"{section}.{key}", v, "a value > 0")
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
    arm = PlanarArm(tuple(float(length) for length in lengths))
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

    dt = pos("control", "step_s")
    delta = pos("control", "differential_motion_deg") * deg
    accept = pos("control", "accept_tolerance")
    fallback = _need(path, data, "control", "fallback")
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
    line = _path(path, data, arm, q0)
    duration = line.duration
    if control.steps(duration) < 1:
        raise ScenarioError(path, "control.step_s", dt, f"at most path.duration_s = {duration}")
    ts = np.linspace(0.0, duration, control.steps(duration) + 1)
    radii = np.linalg.norm(sample(line, ts), axis=1)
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
        obstacles.append(Circle((float(c[0]), float(c[1])), float(obs["radius_mm"]) * mm))

    policy = _need(path, data, "weighting", "policy")
    if policy not in POLICIES:
        raise ScenarioError(path, "weighting.policy", policy, f"one of {list(POLICIES)}")
    G_min = pos("weighting", "G_min")
    if G_min >= 1:
        raise ScenarioError(path, "weighting.G_min", G_min, "a value in (0, 1)")
    floor = pos("weighting", "dexterity_floor")
    if floor > 1:
        raise ScenarioError(path, "weighting.dexterity_floor", floor, "a value in (0, 1]")
    rules_name = _need(path, data, "weighting", "rules")
    rules_path = DATA_DIR / f"fuzzy_{rules_name}.toml"
    if not rules_path.exists():
        rules_path = _resolve(rules_name, path.parent)
        # the scenario's own text stands alone: name the rules file by its absolute path
        data = {**data, "weighting": {**data["weighting"], "rules": str(rules_path.resolve())}}
    weighting = WeightingSettings(
        policy=policy,
        d_min=pos("weighting", "d_min_mm") * mm,
        G_min=G_min,
        Y_max=pos("weighting", "Y_max"),
        dexterity_floor=floor,
        rules=load_rules(rules_path),
    )
    formulation = _formulation(path, data.get("formulation", {}))
    name = data.get("name", path.stem)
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


def with_formulation(sc: Scenario, kind: str) -> Scenario:
    """``sc`` under formulation ``kind`` (its constants kept); the name gains ``@kind``
    unless the kind is the scenario's own."""
    import dataclasses

    if kind not in FORMULATION_KINDS:
        raise ScenarioError(
            Path(sc.source), "formulation.kind", kind, f"one of {list(FORMULATION_KINDS)}"
        )
    if kind == sc.formulation.kind:
        return sc
    form = dataclasses.replace(sc.formulation, kind=kind)
    name = f"{sc.name}@{kind}"
    text = sc.text
    if text:  # keep the self-contained file true to the variant, so it replays as run
        data = tomllib.loads(text)
        data["name"] = name
        data.setdefault("formulation", {})["kind"] = kind
        text = to_text(data)
    return dataclasses.replace(sc, name=name, formulation=form, text=text)


def _formulation(path: Path, table: dict[str, Any]) -> FormulationSettings:
    """The ``[formulation]`` table (optional; missing keys take FormulationSettings'
    defaults), checked: a known kind, 0 <= d_s < d_i, xi > 0."""
    default = FormulationSettings()
    kind = table.get("kind", default.kind)
    if kind not in FORMULATION_KINDS:
        raise ScenarioError(path, "formulation.kind", kind, f"one of {list(FORMULATION_KINDS)}")
    mm = 1e-3
    d_i = float(table.get("influence_distance_mm", default.influence_distance / mm))
    d_s = float(table.get("safety_distance_mm", default.safety_distance / mm))
    xi = float(table.get("damper_gain_mm_s", default.damper_gain / mm))
    if d_s < 0:
        raise ScenarioError(path, "formulation.safety_distance_mm", d_s, "a value >= 0")
    if d_s >= d_i:
        raise ScenarioError(
            path,
            "formulation.safety_distance_mm",
            d_s,
            f"a value below influence_distance_mm {d_i}",
        )
    if xi <= 0:
        raise ScenarioError(path, "formulation.damper_gain_mm_s", xi, "a value > 0")
    return FormulationSettings(kind, d_i * mm, d_s * mm, xi * mm)
