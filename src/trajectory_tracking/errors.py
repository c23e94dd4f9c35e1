"""Exceptions of the package: every bad input raises one of these with a message naming what and where."""


class TrackingError(Exception):
    """Base class of the package's errors."""


class ParameterError(TrackingError, ValueError):
    """A parameter is out of its admissible range (e.g. ``l <= 0``, ``k <= 0``, ``p`` not in [0, 1))."""


class TrajectoryError(TrackingError, ValueError):
    """A trajectory file or message is malformed; the message names the file and line."""


class TrajectoryTooFastError(ParameterError):
    """The trajectory needs more speed than the robot has: (2.18) leaves no room for feedback."""


class BoundUnavailable(TrackingError):
    """A guarantee does not exist for the given parameters (e.g. a constant under a root is negative)."""


def require(condition: bool, name: str, message: str) -> None:
    """Raise :class:`ParameterError` ``"<name>: <message>"`` unless ``condition`` holds.

    Args:
        condition: what must hold.
        name: the parameter's name, as the user writes it (``"l"``, ``"~k"``, ``"--p"``).
        message: what is wrong, e.g. ``"must be > 0, got -1"``.
    """
    if not condition:
        raise ParameterError(f"{name}: {message}")
