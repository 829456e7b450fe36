"""Interior barriers of the workspace of redundant robots (thesis ch. 7).

Sampling (Algorithms 4-5, :mod:`.sampling`), clustering (Algorithm 6, :mod:`.clustering`),
matching (Algorithm 7 with the box sizes (7.5)-(7.7), :mod:`.matching`) and the grid search
for boundaries and interior barriers (Algorithm 8, :mod:`.grid`), plus the redundant robots of
7.3: the 3RRR with 1D manifolds (:mod:`.threerrr`) and the Stewart platform with 1D manifolds
(:mod:`.stewart`).
"""

from kinematics.barriers.clustering import Clustered, cluster
from kinematics.barriers.grid import (
    BarrierParams,
    BarrierPoints,
    BarrierResult,
    CancelFn,
    Cancelled,
    ProgressFn,
    StripResult,
    TaskGrid,
    assemble,
    find_barriers,
    find_barriers_strip,
    node_manifolds,
    strips,
)
from kinematics.barriers.matching import created, joint_rates, match, vanished
from kinematics.barriers.sampling import ManifoldSamples, RedundantProblem, sample_manifolds

__all__ = [
    "BarrierParams",
    "BarrierPoints",
    "BarrierResult",
    "CancelFn",
    "Cancelled",
    "Clustered",
    "ManifoldSamples",
    "ProgressFn",
    "RedundantProblem",
    "StripResult",
    "TaskGrid",
    "assemble",
    "cluster",
    "created",
    "find_barriers",
    "find_barriers_strip",
    "joint_rates",
    "match",
    "node_manifolds",
    "sample_manifolds",
    "strips",
    "vanished",
]
