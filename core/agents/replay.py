"""Experience replay: a fixed-capacity ring of named numpy columns (MC of Table 1)."""

from __future__ import annotations

import numpy as np


class ReplayBuffer:
    """Stores transitions as columns; the oldest are overwritten once ``capacity`` is reached.

    ``spec`` maps a column name to (shape of one entry, dtype).
    """

    def __init__(self, capacity: int, spec: dict[str, tuple[tuple[int, ...], type]]) -> None:
        self.capacity = capacity
        self._cols = {
            name: np.zeros((capacity, *shape), dtype=dtype) for name, (shape, dtype) in spec.items()
        }
        self._next = 0
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def add(self, **row) -> None:
        i = self._next
        for name, col in self._cols.items():
            col[i] = row[name]
        self._next = (i + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def add_batch(self, **rows) -> None:
        """Add len(rows[name]) transitions at once."""
        n = len(next(iter(rows.values())))
        idx = (self._next + np.arange(n)) % self.capacity
        for name, col in self._cols.items():
            col[idx] = rows[name]
        self._next = int((self._next + n) % self.capacity)
        self._size = min(self._size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``batch_size`` rows drawn uniformly with replacement."""
        idx = rng.integers(0, self._size, size=batch_size)
        return {name: col[idx] for name, col in self._cols.items()}

    def state_dict(self) -> dict:
        return {"cols": {k: v.copy() for k, v in self._cols.items()}, "next": self._next, "size": self._size}

    def load_state_dict(self, state: dict) -> None:
        for k, v in state["cols"].items():
            self._cols[k][...] = v
        self._next, self._size = int(state["next"]), int(state["size"])
