"""Which posture method reads a user's own hands best: cross-validation grouped by person.

A palm/fist method that wins on one camera or photo set can lose on another (on the shared
real photos the shape SVM beats the seed's SIFT-BoW-SVM; on another real set the order was
the other way round), so `gesturearm train posture` (method `auto`) tries each of
`classifier.METHODS` on the user's folder and keeps the best. The folds are grouped by
person (`person_groups`): a method is scored on people it was not trained on, as it will
be used. The score of a method is its worse class's recall, averaged over the folds (a
method that reads every hand as a palm scores 0, not 0.5).
"""

from __future__ import annotations

import re

import numpy as np

from perception.errors import PerceptionError
from perception.posture.classifier import CLASSES, METHODS, PostureClassifier

SEPARATOR = re.compile(r"[_\-\s]")


def person_groups(names: list[str]) -> list[str]:
    """Each file's group: its name up to the first `_`, `-` or space (name files as
    `PERSON_anything.png`); a name without one is a group of its own.
    """
    return [SEPARATOR.split(n, maxsplit=1)[0] if SEPARATOR.search(n) else n for n in names]


def cross_validate(crops: list[np.ndarray], labels: list[str], groups: list[str],
                   methods: tuple[str, ...] = METHODS, folds: int = 5, seed: int = 0,
                   progress=None, **params) -> dict:
    """Per method: each class's recall and `score` (the worse class's), averaged over
    grouped stratified folds, and the folds' `score`s; plus how the folds were made.
    `params` go to every `PostureClassifier` (C, vocabulary_size).
    """
    from sklearn.model_selection import StratifiedGroupKFold

    y = np.array(labels)
    n_groups = len(set(groups))
    if n_groups < 2:
        raise PerceptionError("choosing a posture method needs crops of at least 2 persons (file names "
                              "PERSON_xxx.png); give --method to train one without the choice")
    k = min(folds, n_groups, *(int((y == c).sum()) for c in CLASSES))
    if k < 2:
        raise PerceptionError(f"choosing a posture method needs at least 2 crops of each class; got "
                              f"{ {c: int((y == c).sum()) for c in CLASSES} }")
    splits = list(StratifiedGroupKFold(k, shuffle=True, random_state=seed).split(np.zeros(len(y)), y, groups))
    # every file its own group: the names say no person, and the folds are not grouped by one
    out: dict = {"folds": k, "groups": n_groups, "grouped_by_person": n_groups < len(groups), "methods": {}}
    for method in (progress(methods) if progress else methods):
        recalls = []
        for train, test in splits:
            clf = PostureClassifier(method, seed=seed, **params).fit([crops[i] for i in train],
                                                                     [labels[i] for i in train])
            pred = np.array(clf.predict_many([crops[i] for i in test]))
            recalls.append([float(np.mean(pred[y[test] == c] == c)) if np.any(y[test] == c) else np.nan
                            for c in CLASSES])
        r = np.array(recalls)
        per_fold = np.nanmin(r, axis=1)
        out["methods"][method] = {**{c: round(float(np.nanmean(r[:, i])), 4) for i, c in enumerate(CLASSES)},
                                  "score": round(float(np.mean(per_fold)), 4),
                                  "fold_scores": [round(float(v), 4) for v in per_fold]}
    return out


def choose_method(cv: dict) -> str:
    """The method with the best `score`; ties go to the one listed first in METHODS."""
    scores = cv["methods"]
    return max(scores, key=lambda m: (scores[m]["score"], -METHODS.index(m)))
