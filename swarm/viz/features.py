"""The features layer: landmarks coloured by the global labels of a distributed association.

The framework knows which landmark each feature row of an agent is (ground truth, kept for
evaluation); the agents' ``labels`` info says which global label they gave it. A landmark takes
the label most agents gave it.
"""

from __future__ import annotations

import numpy as np


def landmark_labels(n_landmarks: int, feature_ids: dict[int, np.ndarray], labels: dict[int, np.ndarray]) -> np.ndarray:
    """Global label of each landmark (M,), -1 where no agent labelled it: agent i's feature j is
    landmark ``feature_ids[i][j]`` and carries ``labels[i][j]``; the most common label wins."""
    votes: dict[int, dict[int, int]] = {}
    for i, lab in labels.items():
        ids = feature_ids.get(i)
        if ids is None:
            continue
        lab = np.asarray(lab, float)
        m = min(len(ids), len(lab))
        for lm, l in zip(ids[:m], lab[:m]):
            if np.isfinite(l) and l >= 0:
                d = votes.setdefault(int(lm), {})
                d[int(l)] = d.get(int(l), 0) + 1
    out = np.full(n_landmarks, -1, dtype=np.int64)
    for lm, d in votes.items():
        if 0 <= lm < n_landmarks:
            out[lm] = max(d.items(), key=lambda kv: (kv[1], -kv[0]))[0]
    return out

