"""Section 3's weighting: dexterity weights, fuzzy capabilities, the redundant joint, Eq (13).

Given the proximity quantities and the step's bounds, returns the cost weights G and
targets uhat of the per-step QP. Three policies (a scenario names one):

- ``paper_literal``: Eq (13) as printed, G_j = (G_min - 1) / Y_max * gamma*_j + 1 for the
  redundant joint (a more capable joint gets a *smaller* weight);
- ``inverted_eq13``: the corrected reading, G_j = 1 / (Eq 13), from 1 up to 1 / G_min, so a
  more capable joint is pulled *harder* towards uhat_j (docs/MODEL.md, gap 6);
- ``dexterity_only``: never avoids (the weighting of the authors' earlier paper [10]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fuzzy import FuzzyRules
from .proximity import Proximity

POLICIES = ("paper_literal", "inverted_eq13", "dexterity_only")


@dataclass(frozen=True, eq=False)
class WeightingSettings:
    policy: str
    d_min: float  # m, distance margin (the paper's d_ob = 40 mm)
    G_min: float  # Eq (13)
    Y_max: float  # Eq (13)
    dexterity_floor: float  # G of a joint whose motion is purely tangential (Q = 0)
    rules: FuzzyRules
    zero_change: float = 1e-12  # m: |Cd'| at or below this means "cannot affect the link"


@dataclass(frozen=True, eq=False)
class Weighting:
    """The QP's G and uhat (n,), and every intermediate, for the record."""

    G: np.ndarray
    uhat: np.ndarray
    dexterity: np.ndarray  # (n,) Q_i = |V_ei| / |V_ci| (inf when V_ci = 0)
    cd_norm: np.ndarray  # (n_links, n) Cd_ij / max |Cd'| (NaN off the danger set)
    scd_norm: np.ndarray  # (n,) SCd_j / max |SCd|
    gamma: np.ndarray  # (n_links, n) gamma_ij for links in danger (NaN elsewhere)
    gamma_star: np.ndarray  # (n,) Eq (12); NaN for joints that cannot help
    redundant_joint: int  # -1 when no link is in danger or no joint can help


def dexterity(tangential: np.ndarray, orthogonal: np.ndarray) -> np.ndarray:
    """Q_i = |orthogonal_i| / |tangential_i| (inf where the tangential part is 0)."""
    t = np.abs(tangential)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(t > 0, np.abs(orthogonal) / np.where(t > 0, t, 1.0), np.inf)


def dexterity_weights(Q: np.ndarray, floor: float) -> np.ndarray:
    """Monotone map from Q in [0, inf] to G in [floor, 1]: G = floor + (1 - floor) Q / (1 + Q).

    The paper leaves this map to its reference [10]; a joint that mostly moves the end
    effector off the path (large Q) is made expensive, one that moves it along the path
    (small Q) cheap.
    """
    frac = np.where(np.isfinite(Q), Q / (1.0 + np.where(np.isfinite(Q), Q, 0.0)), 1.0)
    return floor + (1.0 - floor) * frac


def eq13(gamma_star: float, G_min: float, Y_max: float) -> float:
    """Eq (13) as printed: 1 for gamma* <= 0, linear to G_min at gamma* = Y_max (clamped)."""
    if gamma_star <= 0:
        return 1.0
    return (G_min - 1.0) / Y_max * min(gamma_star, Y_max) + 1.0


def weigh(
    prox: Proximity,
    tangential: np.ndarray,
    orthogonal: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    s: WeightingSettings,
) -> Weighting:
    """Steps 1-5 of section 3 for one control step. lb, ub: the step's bounds on u."""
    n = tangential.shape[0]
    Q = dexterity(tangential, orthogonal)
    G = dexterity_weights(Q, s.dexterity_floor)
    uhat = np.zeros(n)
    nan_links = np.full((prox.cd.shape[0], n), np.nan)
    if s.policy == "dexterity_only" or not prox.any_danger:
        return Weighting(
            G, uhat, Q, nan_links, np.zeros(n), nan_links.copy(), np.full(n, np.nan), -1
        )
    cd_danger = prox.cd[prox.danger]  # (S, n) Cd'_ij
    scale = np.abs(cd_danger).max()
    cd_norm = cd_danger / scale if scale > 0 else np.zeros_like(cd_danger)
    scd_scale = np.abs(prox.scd).max()
    scd_norm = prox.scd / scd_scale if scd_scale > 0 else np.zeros(n)
    gamma = s.rules.infer(cd_norm, np.broadcast_to(scd_norm, cd_norm.shape))
    cannot = np.abs(cd_danger) <= s.zero_change  # step 2: joint cannot move link
    gamma = np.where(cannot, 0.0, gamma)
    eligible = ~cannot.all(axis=0)
    gamma_star = np.where(eligible, gamma.mean(axis=0), np.nan)  # Eq (12)
    cd_full, gamma_full = nan_links.copy(), nan_links.copy()
    cd_full[prox.danger], gamma_full[prox.danger] = cd_norm, gamma
    if not eligible.any():
        return Weighting(G, uhat, Q, cd_full, scd_norm, gamma_full, gamma_star, -1)
    # Step 4: the largest gamma*; ties go to the smaller dexterity measure Q.
    best = np.nanmax(gamma_star)
    tied = np.flatnonzero(eligible & np.isclose(gamma_star, best, rtol=0, atol=1e-9))
    j = int(tied[np.argmin(Q[tied])])
    # Step 5: uhat_j at the bound in the safe direction, G_j from Eq (13).
    uhat[j] = ub[j] if prox.direction[j] > 0 else lb[j]
    g = eq13(float(gamma_star[j]), s.G_min, s.Y_max)
    G[j] = g if s.policy == "paper_literal" else 1.0 / g
    return Weighting(G, uhat, Q, cd_full, scd_norm, gamma_full, gamma_star, j)
