"""`FlatTreesModel`: the base of the models that run flattened boosted trees
(`perception.kernels.trees`): the hand-centre and hand-candidate models.

What is stored is the trees as `trees.flatten` gives them (plain arrays); what runs
is their packed form, made on load.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from perception.kernels import trees as tree_kernels
from perception.models.base import StoredModel

TREE_ARRAYS = ("nodes", "roots", "outputs", "baseline")


class FlatTreesModel(StoredModel):
    """A `StoredModel` whose fitted state is `self._flat` (the flattened trees)."""

    def __post_init__(self):
        """Untrained: no trees yet (a subclass is a dataclass; `fit` or `load` sets them)."""
        self._flat = None

    @property
    def _flat(self) -> dict | None:
        """The trees as `tree_kernels.flatten` gives them (what is saved)."""
        return self._flat_trees

    @_flat.setter
    def _flat(self, flat: dict | None) -> None:
        self._flat_trees = flat
        self._packed = None if flat is None else tree_kernels.pack(flat)  # what runs

    def _is_fitted(self) -> bool:
        return self._flat is not None

    def _to_arrays(self) -> dict[str, np.ndarray]:
        return {k: self._flat[k] for k in TREE_ARRAYS}

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict[str, Any]):
        obj = cls(**header["params"], meta=header["meta"])
        obj._flat = {"nodes": np.ascontiguousarray(arrays["nodes"], dtype=np.float64),
                     "roots": arrays["roots"].astype(np.int64), "outputs": arrays["outputs"].astype(np.int64),
                     "baseline": arrays["baseline"].astype(np.float64)}
        return obj
