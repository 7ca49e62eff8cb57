"""One sensor's readings of a whole group at one tick, held stacked (what Sensing.observe keeps).

A :class:`Stack` gives ``columns`` (what a batched step reads: a stacked record of agents.batch,
or a sequence of per-agent readings), ``reading(j)`` (agent j's reading record, what a per-agent
step reads) and ``truth(j)`` (the ground truth the framework keeps). Readings and truths are made
on first access: every random draw happened when the stack was made, so the values do not depend
on when (or whether) a reading is read. A reading made from a stack equals, to the bit, the one
the per-agent loop of the same sensor makes (its arrays are views of the stacked ones).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from agents.batch import BearingColumns, CameraColumns, CompassColumns
from agents.observations import StereoReading


class Stack:
    """Base: a sensor's readings of n agents (see the module docstring)."""

    n: int

    def __len__(self) -> int:
        return self.n

    def reading(self, j: int) -> Any:
        raise NotImplementedError

    def truth(self, j: int) -> dict[str, Any]:
        return {}

    @property
    def columns(self) -> Any:
        return LazyReadings(self)

    def pairs(self) -> list[tuple[Any, dict[str, Any]]]:
        """(reading, truth) of every agent: what ``Sensor.observe`` returns."""
        return [(self.reading(j), self.truth(j)) for j in range(self.n)]


class LazyReadings(Sequence):
    """The per-agent readings of a stack, made when indexed."""

    def __init__(self, stack: Stack) -> None:
        self.stack = stack

    def __len__(self) -> int:
        return len(self.stack)

    def __getitem__(self, j):  # type: ignore[override]
        if isinstance(j, slice):
            return [self.stack.reading(i) for i in range(*j.indices(len(self)))]
        return self.stack.reading(range(len(self))[j])


class PairsStack(Stack):
    """Readings made one by one (a sensor without a stacked form, or one rendering images)."""

    def __init__(self, pairs: list[tuple[Any, dict[str, Any]]]) -> None:
        self._pairs = pairs
        self.n = len(pairs)

    def reading(self, j: int) -> Any:
        return self._pairs[j][0]

    def truth(self, j: int) -> dict[str, Any]:
        return self._pairs[j][1]

    @property
    def columns(self) -> Any:
        return [r for r, _ in self._pairs]

    def pairs(self) -> list[tuple[Any, dict[str, Any]]]:
        return self._pairs


class CompassStack(Stack):
    def __init__(self, heading: np.ndarray) -> None:
        self._columns = CompassColumns(heading=heading)
        self.n = len(heading)

    @property
    def columns(self) -> CompassColumns:
        return self._columns

    def reading(self, j: int) -> Any:
        return self._columns.reading(j)


class CameraStack(Stack):
    """Pinhole readings in compressed rows; truth: ``ids``, ``depth`` and ``T_world_camera``."""

    def __init__(self, columns: CameraColumns, depth: np.ndarray, ids: np.ndarray, T_world_camera: np.ndarray) -> None:
        self._columns, self.depth, self.ids, self.T = columns, depth, ids, T_world_camera
        self.n = len(columns)

    @property
    def columns(self) -> CameraColumns:
        return self._columns

    def reading(self, j: int) -> Any:
        return self._columns.reading(j)

    def truth(self, j: int) -> dict[str, Any]:
        a, b = int(self._columns.indptr[j]), int(self._columns.indptr[j + 1])
        return {"ids": self.ids[a:b], "depth": self.depth[a:b], "T_world_camera": self.T[j]}


class StereoStack(Stack):
    """Two eyes' stacks; agent j's reading is the StereoReading of its two camera readings."""

    def __init__(self, left: Stack, right: Stack, baseline: float) -> None:
        self.left, self.right, self.baseline = left, right, baseline
        self.n = len(left)

    def reading(self, j: int) -> Any:
        return StereoReading(left=self.left.reading(j), right=self.right.reading(j), baseline=self.baseline)

    def truth(self, j: int) -> dict[str, Any]:
        return {"left": self.left.truth(j), "right": self.right.truth(j)}


class BearingStack(Stack):
    """Bearing readings in compressed rows; truth: ``ids``."""

    def __init__(self, columns: BearingColumns, ids: np.ndarray) -> None:
        self._columns, self.ids = columns, ids
        self.n = len(columns)

    @property
    def columns(self) -> BearingColumns:
        return self._columns

    def reading(self, j: int) -> Any:
        return self._columns.reading(j)

    def truth(self, j: int) -> dict[str, Any]:
        a, b = int(self._columns.indptr[j]), int(self._columns.indptr[j + 1])
        return {"ids": self.ids[a:b]}


def row_pointers(rows: np.ndarray, n: int) -> np.ndarray:
    """(n + 1,) compressed-row pointers of sorted row numbers ``rows``."""
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return indptr
