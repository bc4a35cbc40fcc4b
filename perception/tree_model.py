"""Persistence shared by the models that run flattened boosted trees
(`tree_kernels.predict`): the hand-centre and hand-candidate models.

A subclass names its file `KIND` (checked on load), the `NAME` its messages use,
and `header()`: the format numbers it writes and accepts only as written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from perception import tree_kernels
from perception.errors import PerceptionError, read_model_file


class FlatTreesFile:
    """`save` / `load` of `self._flat` (the flattened trees) with `self.meta`."""

    KIND: ClassVar[str]
    NAME: ClassVar[str]
    meta: dict[str, Any]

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

    @classmethod
    def header(cls) -> dict[str, int]:
        """The format numbers written beside the trees; a file with others is refused."""
        raise NotImplementedError

    def save(self, path: Path) -> None:
        """Write the flattened trees with their metadata."""
        import joblib

        if self._flat is None:
            raise PerceptionError(f"the {self.NAME} model is not trained; nothing to save")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump({**self.header(), "kind": self.KIND, "meta": self.meta, "trees": self._flat},
                    path)

    @classmethod
    def load(cls, path: Path):
        """Read a model written by `save`; refuses other kinds or formats with a clear error."""
        d = read_model_file(path, cls.KIND, cls.NAME)
        want = cls.header()
        got = {k: d.get(k) for k in want}
        if got != want:
            have = ", ".join(f"{k} {v}" for k, v in got.items())
            reads = ", ".join(f"{k} {v}" for k, v in want.items())
            raise PerceptionError(f"{path} has {cls.NAME}-model {have}; this build reads {reads}")
        obj = cls(meta=d["meta"])
        obj._flat = d["trees"]
        return obj
