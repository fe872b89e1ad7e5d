"""An independent judge of collisions, from a run's stored joint angles alone.

    from bench.results.judge import judge_frame, summarise
    summarise(frame, scenario)        # one run's trajectory frame and its scenario
    judge_frame(frame, scenario).check().frame()   # per step; raises on a disagreement

It recomputes every link's clearance at every stored configuration with its own
distances (``distances``: not the model's ``scenarios/geometry.py``,
``scenarios/proximity.py`` or ``scenarios/spatial/distances.py``), compares them with the
model's stored ``clearance_<l>`` columns (1e-9 m), and judges the motion between steps,
``q_k + s dq_k`` for s in [0, 1], by samples spaced so that no arm point moves more than
0.1 mm between two of them, with the lower bound that spacing guarantees (``judge``'s
docstring gives the bound, ``bodies``' the per-joint rates it rests on; docs/MODEL.md,
"Judging collisions").
"""

from bench.results.judge.bodies import Body, body_of
from bench.results.judge.distances import link_clearances, segment_point_distance
from bench.results.judge.judge import (
    RESOLUTION_M,
    TOLERANCE_M,
    DisagreementError,
    JudgeError,
    Judgement,
    closed_loop_figures,
    judge_frame,
    judge_motion,
    judge_trajectory,
    summarise,
)

__all__ = [
    "RESOLUTION_M",
    "TOLERANCE_M",
    "Body",
    "DisagreementError",
    "JudgeError",
    "Judgement",
    "body_of",
    "closed_loop_figures",
    "judge_frame",
    "judge_motion",
    "judge_trajectory",
    "link_clearances",
    "segment_point_distance",
    "summarise",
]
