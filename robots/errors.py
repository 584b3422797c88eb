"""The robot layer's errors."""

from __future__ import annotations

__all__ = ["RobotError", "RobotFileError"]


class RobotError(ValueError):
    """A robot that is not registered, or a description that cannot be loaded or is not
    usable by the toolkit.  The message names the robot or file and what is wrong."""


class RobotFileError(RobotError):
    """A robot file (TOML) that cannot be read or does not validate.

    Attributes keep the evidence: the file, the key (dotted path; None for the file as a
    whole) and the bad value, shown as `file: key = value: allowed` (as a scenario file's
    errors), or `file: problem`.
    """

    def __init__(self, path: str, key: str | None, value: object, allowed: str) -> None:
        self.path = path
        self.key = key
        self.value = value
        self.allowed = allowed
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        where = f"{path}: " if key is None else f"{path}: {key} = {shown}: "
        super().__init__(" ".join((where + allowed).split()))
