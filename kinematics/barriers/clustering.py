"""Clustering the samples into disjoint self-motion manifolds (thesis 7.2.2, Algorithm 6).

Two samples x, y are "sufficiently close" (line 13 of Algorithm 6) when y lies in the box
L_c centred at x of size s_j^c = sigma_c * 2 * Delta theta_j along each axis, i.e.
|x_j - y_j| <= sigma_c Delta theta_j for every j. In coordinates scaled by the half-sizes
sigma_c Delta theta_j the box is the unit ball of the max-norm, so a ``scipy.spatial.cKDTree``
of the scaled samples answers every box query at once (``query_pairs(1, p=inf)``). The
recursive CLASSIFY of lines 10-17 labels the connected components of the graph of these
pairs; the labels are the same as the recursion's, computed by
``scipy.sparse.csgraph.connected_components`` (no recursion depth limit), and numbered in
order of their first sample, as Algorithm 6 numbers them.

:func:`cluster` finds the same components with the compiled cell hashing and union-find
of :func:`kinematics.barriers._kernels.scaled_components` (several times faster than the
kd-tree in six dimensions); :func:`cluster_reference` is the kd-tree version, and a test checks that
both give the same labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from kinematics.barriers._kernels import scaled_components
from kinematics.barriers.sampling import ManifoldSamples

#: sigma_c of the examples of 7.3 (table 7.1)
SIGMA_C = 1.5


@dataclass(frozen=True)
class Clustered:
    """M(t) scaled by the box half-sizes (``scaled = theta / scale``), the number N(t) of
    disjoint manifolds and the label B(theta, t) of every sample."""

    samples: ManifoldSamples
    scale: np.ndarray
    scaled: np.ndarray
    count: int
    labels: np.ndarray


def _scaled(samples: ManifoldSamples, sigma_c: float) -> tuple[np.ndarray, np.ndarray]:
    if not sigma_c >= 1.0:
        raise ValueError("sigma_c: the clustering factor must be >= 1")
    scale = sigma_c * np.asarray(samples.step, dtype=float)
    return scale, samples.theta / scale


def cluster(samples: ManifoldSamples, sigma_c: float = SIGMA_C) -> Clustered:
    """Algorithm 6 with the box half-sizes ``scale = sigma_c * Delta theta``."""
    if not sigma_c >= 1.0:
        raise ValueError("sigma_c: the clustering factor must be >= 1")
    scale = sigma_c * np.asarray(samples.step, dtype=float)
    u, count, labels = scaled_components(samples.theta, scale)
    return Clustered(samples, scale, u, count, labels)


def cluster_reference(samples: ManifoldSamples, sigma_c: float = SIGMA_C) -> Clustered:
    """Algorithm 6 on the kd-tree T(t) of the scaled samples (``cKDTree.query_pairs``)."""
    scale, u = _scaled(samples, sigma_c)
    n = len(u)
    if n == 0:
        return Clustered(samples, scale, u, 0, np.zeros(0, dtype=np.int64))
    tree = cKDTree(u)
    pairs = tree.query_pairs(1.0 + 1e-12, p=np.inf, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, raw = connected_components(graph, directed=False)
    # renumber by first occurrence (line 5 picks the first pending point)
    _, first = np.unique(raw, return_index=True)
    order = np.argsort(first)
    relabel = np.empty(count, dtype=np.int64)
    relabel[order] = np.arange(count)
    return Clustered(samples, scale, u, int(count), relabel[raw])
