"""Mamdani (max-min) fuzzy inference with centre-of-gravity defuzzification, vectorised.

Two inputs (the normalised change of distance Cd'_ij and the normalised sum SCd_j, both
in [-1, 1]) and one output (the capability gamma_ij). Membership functions are triangles
``(a, b, c)`` (``a == b`` or ``b == c`` makes a shoulder); the rule table maps each pair of
input labels to an output label. All of it is data, loaded from a TOML file
(``scenarios/data/fuzzy_paper.toml``) and validated on load.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ScenarioError
from .toml_files import read_toml


def triangles(x: np.ndarray, abc: np.ndarray) -> np.ndarray:
    """Membership of every x in every triangle: x (...,), abc (L, 3) -> (..., L) in [0, 1]."""
    a, b, c = abc[:, 0], abc[:, 1], abc[:, 2]
    xe = np.asarray(x, dtype=float)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(b > a, (xe - a) / np.where(b > a, b - a, 1.0), np.where(xe >= a, 1.0, 0.0))
        fall = np.where(c > b, (c - xe) / np.where(c > b, c - b, 1.0), np.where(xe <= c, 1.0, 0.0))
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


def centroid(x: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Exact centre of gravity of the piecewise-linear membership ``mu`` sampled at ``x``.

    x (M,), mu (..., M) -> (...,). Each interval is a trapezoid; returns 0 where the
    total area is 0 (no rule fired).
    """
    h = np.diff(x)
    y1, y2 = mu[..., :-1], mu[..., 1:]
    area = 0.5 * h * (y1 + y2)
    moment = h / 6.0 * (y1 * (2 * x[:-1] + x[1:]) + y2 * (x[:-1] + 2 * x[1:]))
    total = area.sum(axis=-1)
    return np.where(total > 0, moment.sum(axis=-1) / np.where(total > 0, total, 1.0), 0.0)


@dataclass(frozen=True, eq=False)
class FuzzyRules:
    """A two-input, one-output Mamdani system (see module docstring)."""

    input_labels: tuple[str, ...]
    input_mf: np.ndarray  # (L_in, 3), on [-1, 1]
    output_labels: tuple[str, ...]
    output_mf: np.ndarray  # (L_out, 3), on the output universe
    universe: np.ndarray  # (M,) sample points of the output
    table: np.ndarray  # (L_in, L_in) int: output label index; rows Cd', columns SCd
    source: str = ""

    def infer(self, cd: np.ndarray, scd: np.ndarray) -> np.ndarray:
        """gamma for each pair (cd, scd), inputs clipped to [-1, 1]; same broadcast shape."""
        cd, scd = np.broadcast_arrays(np.clip(cd, -1, 1), np.clip(scd, -1, 1))
        shape = cd.shape
        m1 = triangles(cd.ravel(), self.input_mf)  # (K, L)
        m2 = triangles(scd.ravel(), self.input_mf)  # (K, L)
        fire = np.minimum(m1[:, :, None], m2[:, None, :])  # (K, L, L) rule strengths
        onehot = np.eye(len(self.output_labels))[self.table]  # (L, L, O)
        clip = (fire[..., None] * onehot).max(axis=(1, 2))  # (K, O) max over rules
        out_mu = triangles(self.universe, self.output_mf).T  # (O, M)
        agg = np.minimum(clip[:, :, None], out_mu[None]).max(axis=1)  # (K, M) max-min
        return centroid(self.universe, agg).reshape(shape)


def _triangle_table(path: Path, section: str, entry: dict, labels: list[str]) -> np.ndarray:
    rows = []
    for lab in labels:
        if lab not in entry:
            raise ScenarioError(
                path, f"{section}.{lab}", "missing", "a triangle [a, b, c] for every label"
            )
        tri = entry[lab]
        if (
            not isinstance(tri, list)
            or len(tri) != 3
            or not all(isinstance(v, (int, float)) and np.isfinite(v) for v in tri)
        ):
            raise ScenarioError(path, f"{section}.{lab}", tri, "three finite numbers [a, b, c]")
        if not tri[0] <= tri[1] <= tri[2] or tri[0] == tri[2]:
            raise ScenarioError(path, f"{section}.{lab}", tri, "a <= b <= c with a < c")
        rows.append([float(v) for v in tri])
    extra = set(entry) - set(labels) - {"labels", "universe", "resolution"}
    if extra:
        raise ScenarioError(path, f"{section}", sorted(extra), f"only labels {labels}")
    return np.array(rows)


def load_rules(path: str | Path) -> FuzzyRules:
    """Load and validate a rules file (format: see ``scenarios/data/fuzzy_paper.toml``)."""
    path = Path(path)
    data = read_toml(path)
    for key in ("input", "output", "rules"):
        if key not in data:
            raise ScenarioError(path, key, "missing", "sections input, output, rules")
    extra = set(data) - {"input", "output", "rules", "description"}
    if extra:
        raise ScenarioError(
            path, "(top level)", sorted(extra), "only input, output, rules, description"
        )
    inp, out, rules = data["input"], data["output"], data["rules"]
    in_labels = inp.get("labels")
    out_labels = out.get("labels")
    for sec, labs in (("input.labels", in_labels), ("output.labels", out_labels)):
        if (
            not isinstance(labs, list)
            or not labs
            or not all(isinstance(s, str) for s in labs)
            or len(set(labs)) != len(labs)
        ):
            raise ScenarioError(path, sec, labs, "a list of distinct label names")
    in_mf = _triangle_table(path, "input", inp, in_labels)
    if in_mf.min() < -1 or in_mf.max() > 1:
        raise ScenarioError(
            path, "input", in_mf.tolist(), "triangles inside the normalised range [-1, 1]"
        )
    out_mf = _triangle_table(path, "output", out, out_labels)
    uni = out.get("universe")
    res = out.get("resolution", 801)
    if not (isinstance(uni, list) and len(uni) == 2 and uni[0] < uni[1]):
        raise ScenarioError(path, "output.universe", uni, "[low, high] with low < high")
    if not isinstance(res, int) or res < 11:
        raise ScenarioError(path, "output.resolution", res, "an integer >= 11")
    if out_mf.min() < uni[0] or out_mf.max() > uni[1]:
        raise ScenarioError(path, "output", out_mf.tolist(), f"triangles inside the universe {uni}")
    columns = rules.get("columns")
    if columns is None or sorted(columns) != sorted(in_labels):
        raise ScenarioError(path, "rules.columns", columns, f"a permutation of {in_labels}")
    table = np.zeros((len(in_labels), len(in_labels)), dtype=int)
    for key in set(rules) - {"columns"} - set(in_labels):
        raise ScenarioError(
            path, f"rules.{key}", rules[key], f"rows named by input labels {in_labels}"
        )
    for r, row_label in enumerate(in_labels):
        row = rules.get(row_label)
        if not isinstance(row, list) or len(row) != len(columns):
            raise ScenarioError(path, f"rules.{row_label}", row, f"{len(columns)} output labels")
        for lab, col_label in zip(row, columns):
            if lab not in out_labels:
                raise ScenarioError(path, f"rules.{row_label}", lab, f"one of {out_labels}")
            table[r, in_labels.index(col_label)] = out_labels.index(lab)
    return FuzzyRules(
        input_labels=tuple(in_labels),
        input_mf=in_mf,
        output_labels=tuple(out_labels),
        output_mf=out_mf,
        universe=np.linspace(uni[0], uni[1], res),
        table=table,
        source=str(path),
    )
