"""Local association F(S_i, S_j): match one robot's features with a neighbour's.

Source: 000_591438af36df7527.txt, "Distributed Data Association": robot i runs a local
association method F on its features S_i and each neighbour's S_j, giving the 0/1 matrix
A_ij = F(S_i, S_j) = F(S_j, S_i)^T = A_ji^T, with A_ii = I; [A_ij]_{r,s} = 1 when f_r^i and
f_s^j are associated. Each link keeps its matching error (the descriptor distance), which the
maximum error cut uses.

The matcher is mutual nearest neighbours in descriptor space (L2), with an absolute distance
gate ``max_dist`` and a symmetric Lowe ratio test (the best distance must be below ``ratio``
times the second best, both along the row and along the column): the project's one matcher,
:func:`agents.vision.features.match_descriptors` (exact L2). It makes real mistakes: a
feature whose landmark the neighbour does not see can still find a mutual nearest neighbour under
the gate (a spurious link), and noise can swap close descriptors.

Symmetry A_ij = A_ji^T holds bit for bit: both robots call :func:`match_pair` with the two sets
in the canonical order (lower robot index first) on the same received bytes, and the higher
robot transposes the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.vision import features


@dataclass(frozen=True)
class PairLinks:
    """Links between robot i's features ``mine`` and neighbour j's features ``theirs``, with the
    matching error ``err`` of each link (all (L,)). This is the sparse form of A_ij."""

    mine: np.ndarray
    theirs: np.ndarray
    err: np.ndarray

    def __len__(self) -> int:
        return int(len(self.mine))

    def matrix(self, m_i: int, m_j: int) -> np.ndarray:
        """Dense 0/1 A_ij (m_i, m_j)."""
        A = np.zeros((m_i, m_j), dtype=np.int8)
        A[self.mine, self.theirs] = 1
        return A


def descriptor_distances(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Pairwise L2 distances (m1, m2) in float64 (one matrix product: the "gram" method of
    :func:`agents.vision.features.descriptor_distances`)."""
    return features.descriptor_distances(d1, d2, "gram")


def match_pair(d_lo: np.ndarray, d_hi: np.ndarray, max_dist: float, ratio: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mutual nearest neighbours between two descriptor sets; returns (idx_lo, idx_hi, dist).

    Kept when dist < ``max_dist`` and, for ``ratio`` < 1, dist < ratio * the second-best distance
    of the row and of the column. ``ratio`` in (0, 1]: 1 disables the ratio test. Call it with
    the lower robot's set first.
    """
    if not max_dist > 0:
        raise ValueError(f"max_dist: expected a number > 0, got {max_dist!r}")
    if not 0 < ratio <= 1:
        raise ValueError(f"ratio: expected a number in (0, 1], got {ratio!r}")
    m = features.match_descriptors(
        d_lo, d_hi, metric="exact", mutual=True, ratio=None if ratio == 1.0 else ratio, ratio_both=True,
        max_distance=np.nextafter(float(max_dist), -np.inf),  # the strict gate dist < max_dist
    )
    return m.idx1, m.idx2, m.distance


def local_links(me: int, d_me: np.ndarray, other: int, d_other: np.ndarray, max_dist: float, ratio: float = 1.0) -> PairLinks:
    """A_{me,other} in sparse form, computed in the canonical order so both robots agree."""
    if me == other:
        raise ValueError("A_ii = I: a robot does not match its features with themselves")
    if me < other:
        a, b, e = match_pair(d_me, d_other, max_dist, ratio)
        return PairLinks(a, b, e)
    b, a, e = match_pair(d_other, d_me, max_dist, ratio)
    order = np.lexsort((b, a))
    return PairLinks(a[order], b[order], e[order])
