"""One reading of the paper as a scenario: the case's file data with the reading's values.

A reading maps parameter names (``bench.fit.space.PARAMETERS``) to values in file units
(mm, degrees). ``build_reading`` writes it as a self-contained scenario text and the text
of its obstacle-free twin, or raises ``ReadingSkipped`` with the reason when the reading
makes no valid scenario (the start pose inside the obstacle, the path out of reach, the
desired path through the obstacle, no configuration reaching the printed start): such a
reading is recorded with its reason and never scored.

Conventions (docs/MODEL.md, gap 1 and "Fitting the open readings"):

- ``obstacle_x_mm`` / ``obstacle_y_mm`` are the centre in the arm's base frame, so moving
  the base (``start = "printed_base"``) moves the obstacle with it;
- ``mf_scale`` scales every input membership breakpoint strictly inside (-1, 1) by the
  factor (clipped to [-1, 1]); the shoulders at -1 and 1 stay, so every input keeps a label;
- the free twin keeps the reading's kinematics, start and dexterity floor, and the case's
  own weighting otherwise (an obstacle-free run never uses d_min, the policy or the rules).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import ScenarioError
from scenarios.config import DATA_DIR, from_text, to_text
from scenarios.kinematics import PlanarArm, nearest_configuration
from scenarios.paths import sample
from scenarios.toml_files import dump_toml, read_toml


class ReadingSkipped(Exception):
    """A reading that makes no valid scenario; ``str()`` is the reason."""


@dataclass(frozen=True)
class Reading:
    """A built reading: its values, and the scenario texts of the run and of its free twin."""

    index: int
    values: dict[str, Any]
    text: str
    free_text: str


def scaled_rules(rules: str, scale: float, out_dir: Path) -> Path:
    """The rule file ``rules`` (a shipped name or a path) with its input membership
    breakpoints scaled by ``scale`` (module docstring), written once into ``out_dir``."""
    src = DATA_DIR / f"fuzzy_{rules}.toml" if not rules.endswith(".toml") else Path(rules)
    dest = out_dir / f"fuzzy_{Path(src).stem.removeprefix('fuzzy_')}_mf{scale:.6g}.toml"
    if dest.exists():
        return dest
    data = read_toml(src)
    inp = data["input"]
    for label in inp["labels"]:
        inp[label] = [v if abs(v) >= 1 else float(np.clip(v * scale, -1, 1)) for v in inp[label]]
    data["description"] = (
        f"{data.get('description', '').strip()}\n\nInput breakpoints scaled by {scale:g} "
        "(bench/fit/reading.py, mf_scale)."
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_suffix(".tmp")
    tmp.write_text(dump_toml(data))
    tmp.replace(dest)
    return dest


def _arm(data: dict[str, Any]) -> PlanarArm:
    lengths = tuple(float(x) * 1e-3 for x in data["robot"]["link_lengths_mm"])
    return PlanarArm(lengths, absolute=data.get("kinematics", {}).get("angles") == "absolute")


def build_reading(
    index: int,
    values: dict[str, Any],
    case_data: dict[str, Any],
    printed_start_mm: tuple[float, float],
    rules_dir: Path,
    name: str,
) -> Reading:
    """The scenario texts of reading ``values`` of the case whose merged file data is
    ``case_data`` (``scenarios.config.merged_data``), named ``name`` and ``name_free``.

    Raises
    ------
    ReadingSkipped
        When the reading makes no valid scenario; the message is the reason.
    """
    d = copy.deepcopy(case_data)
    d["name"] = name
    d["description"] = f"reading {index} of a fit (bench/fit): {values}"
    if "angles" in values:
        d.setdefault("kinematics", {})["angles"] = values["angles"]
    base = np.zeros(2)
    a = np.asarray(printed_start_mm, dtype=float)
    start = values.get("start", "end_effector")
    if start != "end_effector":
        if d["path"].get("kind") != "line":
            raise ReadingSkipped(f"start = {start!r} needs a line path (the paper's)")
        arm, deg = _arm(d), math.pi / 180
        q0 = np.asarray(d["initial"]["q_deg"], dtype=float) * deg
        if start == "printed_base":
            base = a - arm.forward(q0) * 1e3
            d.setdefault("kinematics", {})["base_mm"] = [round(float(x), 6) for x in base]
        else:  # printed_ik
            q = nearest_configuration(
                arm,
                a * 1e-3,
                q0,
                np.asarray(d["robot"]["joint_min_deg"], dtype=float) * deg,
                np.asarray(d["robot"]["joint_max_deg"], dtype=float) * deg,
            )
            if q is None:
                raise ReadingSkipped(
                    f"no configuration within the joint limits reaches the printed start "
                    f"{list(printed_start_mm)} mm"
                )
            d["initial"]["q_deg"] = [round(float(x) / deg, 6) for x in q]
        d["path"] = {k: v for k, v in d["path"].items() if k not in ("start", "start_mm")}
        d["path"]["start_mm"] = [float(x) for x in a]
    w = d["weighting"]
    if "dexterity_floor" in values:
        w["dexterity_floor"] = float(values["dexterity_floor"])
    free = copy.deepcopy(d)
    free["name"], free["obstacles"] = f"{name}_free", []
    free["description"] = f"the obstacle-free twin of {name}"
    for key, wkey in (("d_min_mm", "d_min_mm"), ("policy", "policy")):
        if key in values:
            w[wkey] = values[key]
    if "mf_scale" in values and float(values["mf_scale"]) != 1.0:
        w["rules"] = str(scaled_rules(w["rules"], float(values["mf_scale"]), rules_dir).resolve())
    obstacles = d.get("obstacles", [])
    if obstacles and {"obstacle_x_mm", "obstacle_y_mm", "radius_mm"} & set(values):
        if len(obstacles) != 1:
            raise ReadingSkipped("obstacle parameters need a case with one obstacle")
        own = obstacles[0]
        offset = np.array(
            [
                values.get("obstacle_x_mm", own["centre_mm"][0]),
                values.get("obstacle_y_mm", own["centre_mm"][1]),
            ],
            dtype=float,
        )
        centre = base + offset
        d["obstacles"] = [
            {
                "centre_mm": [round(float(x), 6) for x in centre],
                "radius_mm": float(values.get("radius_mm", own["radius_mm"])),
            }
        ]
    text, free_text = to_text(d), to_text(free)
    src = Path(f"{name}.toml")  # names the reading in a skip reason, wherever it runs
    try:
        sc = from_text(text, src)
        from_text(free_text, src.with_name(f"{name}_free.toml"))
    except ScenarioError as exc:
        raise ReadingSkipped(str(exc)) from None
    ts = np.linspace(0.0, sc.path.duration, sc.steps + 1)
    pts = sample(sc.path, ts)
    for ob in sc.obstacles:
        gap = float(np.min(np.linalg.norm(pts - np.asarray(ob.centre), axis=1))) - ob.radius
        if gap < 0:
            raise ReadingSkipped(
                f"the desired path enters the obstacle at {[round(c * 1e3, 3) for c in ob.centre]}"
                f" mm (by {-gap * 1e3:.1f} mm): no reading can track it without collision"
            )
    return Reading(index, dict(values), text, free_text)
