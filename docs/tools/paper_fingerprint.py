"""Fingerprints of the paper cases' closed loops with the reference (bit-for-bit check).

Run it at two commits and compare the lines: equal digests mean every QP (G, uhat, A, b,
lb, ub), every reference answer and every joint angle of the four shipped scenarios are
bit-for-bit the same.

    PYTHONPATH=. python docs/tools/paper_fingerprint.py
"""

from __future__ import annotations

import hashlib

import numpy as np

import scenarios
import solvers


def fingerprint(name: str) -> str:
    """sha256 over every step's QP arrays, answer and configuration of ``name``'s run."""
    tr = scenarios.simulate(scenarios.load(name), solvers.make("reference"))
    h = hashlib.sha256()
    for s in tr.steps:
        for a in (s.qp.G, s.qp.uhat, s.qp.A, s.qp.b, s.qp.lb, s.qp.ub, s.u, s.q):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    assert tr.final_q is not None
    h.update(tr.final_q.tobytes())
    return h.hexdigest()


if __name__ == "__main__":
    for name in scenarios.names():
        print(name, fingerprint(name))
