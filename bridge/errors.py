"""The project's one base exception; every package raises subclasses of it."""


class GesturearmError(Exception):
    """Base class of every error raised on purpose by gesturearm."""
