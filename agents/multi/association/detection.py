"""Detection of inconsistent associations in a propagated row.

Source: 000_591438af36df7527.txt, "Distributed Data Association": "for each of its features
f_r^i, robot i obtains all f_s^j connected to f_r^i through a path, and detects the inconsistent
ones"; an inconsistency is two features of the same robot joined by a path ("no two features
from the same robot related by a path" is the consistency condition).

Given a component's members (a converged row), its *conflicting features* are the members whose
robot holds more than one feature of the component; the component is inconsistent when it has
any. They are the roots of the tree-based resolution.
"""

from __future__ import annotations

import numpy as np

from agents.multi.association.labels import robot_of


def conflicting(members: np.ndarray) -> np.ndarray:
    """Conflicting keys (sorted as given) of a component's members."""
    members = np.asarray(members, dtype=np.int64)
    if len(members) < 2:
        return members[:0]
    rob = robot_of(members).tolist()
    count: dict[int, int] = {}
    for r in rob:
        count[r] = count.get(r, 0) + 1
    if len(count) == len(rob):
        return members[:0]
    return members[np.array([count[r] > 1 for r in rob])]
