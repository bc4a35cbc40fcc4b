"""Perception errors."""

from __future__ import annotations

from bridge.errors import GesturearmError


class PerceptionError(GesturearmError):
    """A depth frame or source that cannot be used; the message names the file and the problem."""


def read_model_file(path, kind: str, name: str | None = None) -> dict:
    """The dict a model's `save` wrote with joblib at `path`, of `kind`; a PerceptionError
    naming the file when it is missing, unreadable or of another kind (`name`: the model's
    name in those messages, default `kind`).
    """
    from pathlib import Path

    import joblib

    path, name = Path(path), name or kind
    if not path.is_file():
        raise PerceptionError(f"no {name} model at {path}")
    try:
        d = joblib.load(path)
    except Exception as exc:  # noqa: BLE001 - any unpickling problem
        raise PerceptionError(f"{path} is not a readable model: {exc}") from exc
    if not isinstance(d, dict) or d.get("kind") != kind:
        raise PerceptionError(f"{path} is not a {name} model")
    return d
