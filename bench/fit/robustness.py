"""The robustness study of a search: for each claim, the share of plausible readings under
which it holds, and whether it survives small perturbations of the best reading.

Plausible readings are the scored ones (every reading of the space that makes a valid
scenario). The perturbations (the space's ``[perturb]`` table) move the obstacle by a
few mm along +-x and +-y, d_min by +-``d_min_mm``, switch to the other Eq 13 policy and
scale the membership breakpoints by each factor. A claim is

- ``robust``: it holds under the best reading and under every valid perturbation;
- ``fragile``: it holds under the best reading but not under some perturbation (named);
- ``elsewhere``: it fails under the best reading but holds under some other reading;
- ``never``: it holds under no reading evaluated; the reason is what the best reading's
  trajectory shows for it (the claim's measured text).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bench.results.claims import load_claims

from .search import Scored
from .space import PARAMETERS, Space


@dataclass(frozen=True)
class ClaimRobustness:
    """One claim's row of the study."""

    claim: str
    text: str
    share: float  # of the scored readings of the search, in [0, 1]
    held_best: bool
    perturbations_held: int
    perturbations: int
    failed_under: tuple[str, ...]
    verdict: str  # robust, fragile, elsewhere, never
    reason: str


def perturbations(best: dict[str, Any], space: Space) -> list[tuple[str, dict[str, Any]]]:
    """Labelled readings near ``best`` (``[perturb]`` of the space; defaults: 3 mm, 5 mm,
    factors 0.9 and 1.1). A value the case keeps (not in ``best``) is perturbed from the
    case's own, so every perturbation names its parameter explicitly."""
    p = {"obstacle_mm": 3.0, "d_min_mm": 5.0, "mf_scale": [0.9, 1.1], **space.perturb}
    out: list[tuple[str, dict[str, Any]]] = []
    for axis in ("x", "y"):
        key = f"obstacle_{axis}_mm"
        if key in best:
            for s in (-1, 1):
                out.append(
                    (
                        f"obstacle {axis} {s * p['obstacle_mm']:+g} mm",
                        {**best, key: best[key] + s * p["obstacle_mm"]},
                    )
                )
    if "d_min_mm" in best:
        for s in (-1, 1):
            out.append(
                (
                    f"d_min {s * p['d_min_mm']:+g} mm",
                    {**best, "d_min_mm": best["d_min_mm"] + s * p["d_min_mm"]},
                )
            )
    policies = PARAMETERS["policy"][1]
    if "policy" in best:
        for other in policies:
            if other != best["policy"]:
                out.append((f"policy {other}", {**best, "policy": other}))
    scale = float(best.get("mf_scale", 1.0))
    for f in p["mf_scale"]:
        out.append((f"membership x{f:g}", {**best, "mf_scale": round(scale * f, 9)}))
    return out


def study(
    search_rows: list[Scored],
    best: Scored,
    perturbed: list[tuple[str, Scored]],
    claims_file: Any = None,
) -> list[ClaimRobustness]:
    """The table (module docstring), one row per claim the best reading judged."""
    texts = {c.id: c.text for c in (load_claims(claims_file) if claims_file else load_claims())}
    scored = [r for r in search_rows if not r.skipped]
    valid = [(label, r) for label, r in perturbed if not r.skipped]
    out = []
    for cid, match, measured in best.verdicts:
        if match is None:
            continue
        held_in = sum(1 for r in scored if any(c == cid and m is True for c, m, _ in r.verdicts))
        share = held_in / len(scored) if scored else 0.0
        failed = tuple(
            label for label, r in valid if not any(c == cid and m is True for c, m, _ in r.verdicts)
        )
        held_p = len(valid) - len(failed)
        anywhere = held_in > 0 or match is True or held_p > 0
        if match is True:
            verdict = "robust" if not failed else "fragile"
            reason = "" if not failed else "fails under " + ", ".join(failed)
        elif anywhere:
            verdict, reason = "elsewhere", f"at the best reading: {measured}"
        else:
            verdict, reason = "never", measured
        out.append(
            ClaimRobustness(
                cid,
                texts.get(cid, ""),
                share,
                match is True,
                held_p,
                len(valid),
                failed,
                verdict,
                reason,
            )
        )
    return out
