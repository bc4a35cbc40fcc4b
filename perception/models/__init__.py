"""The one way a learnt model is stored: arrays in `.npz` + metadata in `.json`, no pickle.

- `StoredModel` (`base`): the base every learnt model derives from (hyper-parameters in
  `__init__`, `fit` returns self, `save` / `load`);
- `store`: the file format (`save`, `load`, `ModelFileError`);
- `numeric`: fitted numbers with their numpy inference (standardiser, RBF SVM, k-means,
  MLP, logistic regression, discrete HMM);
- `FlatTreesModel` (`trees`): the base of the boosted-tree models.

This folder also holds the shipped default models (`SHIPPED_DIR`, see its README).
"""

from pathlib import Path

from perception.models.base import StoredModel
from perception.models.store import ModelFileError
from perception.models.trees import FlatTreesModel

SHIPPED_DIR = Path(__file__).resolve().parent

__all__ = ["SHIPPED_DIR", "FlatTreesModel", "ModelFileError", "StoredModel"]
