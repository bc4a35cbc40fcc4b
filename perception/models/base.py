"""`StoredModel`: the base of every learnt model, in the scikit-learn spirit.

A subclass keeps its hyper-parameters in `__init__` (stored as attributes of the same
names), learns in `fit` (which returns self), and says what it stores:

- `KIND` and `FORMAT`: the file's kind and format version (bumped when what is stored
  or how it is read changes; an old file is then refused with a clear error);
- `_to_arrays()`: the fitted numbers as a dict of arrays;
- `_from_arrays(arrays, header)`: the fitted state back from them (a classmethod that
  builds the model from `header["params"]` first);
- `_classes()`: the class names, when it has any; `_fitted_json()`: fitted scalars
  (thresholds) kept as JSON; `_requires()`: the formats of other parts it was fitted on.

`save(path)` and `load(path)` then go through `perception.models.store`: `.npz` arrays
and `.json` metadata, no pickle.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from perception.models import store


class StoredModel:
    """Save / load of a fitted model as arrays + JSON (see the module's docstring)."""

    KIND: ClassVar[str]
    FORMAT: ClassVar[int]
    meta: dict[str, Any]

    @classmethod
    def _param_names(cls) -> list[str]:
        return [p for p in inspect.signature(cls.__init__).parameters
                if p not in ("self", "meta", "config")]

    def get_params(self) -> dict[str, Any]:
        """The hyper-parameters `__init__` took (scikit-learn's convention)."""
        return {p: getattr(self, p) for p in self._param_names()}

    def _to_arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict[str, Any]):
        raise NotImplementedError

    def _classes(self) -> list[str] | None:
        return None

    def _fitted_json(self) -> dict[str, Any]:
        """Fitted scalars (thresholds, counts) stored as JSON beside the arrays."""
        return {}

    @classmethod
    def _requires(cls) -> dict[str, int]:
        """Format numbers of other parts the model was fitted on (e.g. the features'),
        written beside it and checked on load.
        """
        return {}

    def _is_fitted(self) -> bool:
        raise NotImplementedError

    def save(self, path: str | Path) -> Path:
        """Write the fitted model as `path`.npz + `path`.json; returns the .npz path."""
        if not self._is_fitted():
            raise store.ModelFileError(f"the {self.KIND} model is not trained; nothing to save")
        return store.save(path, self.KIND, self.FORMAT, self._to_arrays(), meta=getattr(self, "meta", {}),
                          params=self.get_params(), classes=self._classes(), requires=self._requires(),
                          fitted=self._fitted_json())

    @classmethod
    def load(cls, path: str | Path):
        """Read a model written by `save`; refuses other kinds, formats or broken files with
        an error naming the file and how to retrain.
        """
        arrays, header = store.load(path, cls.KIND, cls.FORMAT)
        want = cls._requires()
        got = {k: header.get("requires", {}).get(k) for k in want}
        if got != want:
            raise store.ModelFileError(
                f"{store.stem(path)} is a {cls.KIND} model fitted on {got}; this build computes "
                f"{want}: {store.remedy(cls.KIND)}")
        try:
            return cls._from_arrays(arrays, header)
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            raise store.ModelFileError(
                f"{store.stem(path)} is a {cls.KIND} model of format {cls.FORMAT} but its "
                f"contents do not fit it ({type(exc).__name__}: {exc}); {store.remedy(cls.KIND)}"
            ) from exc
