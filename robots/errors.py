"""The robot layer's one error."""

from __future__ import annotations

__all__ = ["RobotError"]


class RobotError(ValueError):
    """A robot that is not registered, or a description that cannot be loaded or is not
    usable by the toolkit.  The message names the robot or file and what is wrong."""
