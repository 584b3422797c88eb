"""Checks for values read from a TOML file: each failure is a `ScenarioError` that names
the file, the key (dotted path) and the bad value (shortened when long), and says what
is allowed.  The limits themselves are data, in `bench.limits`; reading a file within
them is `read_text_file`."""

from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path
from typing import overload

from mmbench.bench.errors import ScenarioError
from mmbench.bench.limits import MAX_STEPS, NAME_PATTERN, NAME_RE, Bound, clip


class Checker:
    """Validates the values of one file; `path` names the file in every error."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str, value: object, allowed: str) -> ScenarioError:
        err = ScenarioError(self.path, key, clip(value), allowed)
        err.value = value  # the evidence whole; the message shows it shortened
        return err

    def keys(self, table: dict, prefix: str, allowed: set[str], required: set[str]) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(
                    f"{prefix}{clip(k)}",
                    table[k],
                    f"unknown key (allowed: {', '.join(sorted(allowed))})",
                )
        for k in sorted(required):
            if k not in table:
                raise self.fail(f"{prefix}{k}", None, "required key is missing")

    def number(self, v: object, key: str, bound: Bound) -> float:
        """A finite number within `bound` (an integer too large for a float is refused,
        never an `OverflowError`)."""
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(key, v, "must be a number")
        try:
            x = float(v)
        except OverflowError:
            raise self.fail(key, v, bound.describe()) from None
        if not math.isfinite(x):
            raise self.fail(key, v, "must be finite")
        if not bound.allows(x):
            raise self.fail(key, v, bound.describe())
        return x

    @overload
    def vector(self, v: object, key: str, bound: Bound) -> tuple[float, float, float]: ...
    @overload
    def vector(self, v: object, key: str, bound: Bound, n: int | None) -> tuple[float, ...]: ...
    def vector(self, v: object, key: str, bound: Bound, n: int | None = 3) -> tuple[float, ...]:
        """A list of `n` numbers (3 unless told; `None`: any count), each within `bound`."""
        if not isinstance(v, list) or (n is not None and len(v) != n):
            want = f"a list of {n} numbers" if n else "a list of numbers"
            raise self.fail(key, v, f"must be {want}")
        return tuple(self.number(x, f"{key}[{i}]", bound) for i, x in enumerate(v))

    def items(self, v: object, key: str, lo: int, hi: int, what: str) -> list:
        """A TOML array of `lo` to `hi` entries (`what` says what each one is)."""
        if not isinstance(v, list) or not lo <= len(v) <= hi:
            raise self.fail(key, v, f"must be a list of {lo} to {hi} {what}")
        return v

    def string(self, v: object, key: str, max_chars: int | None = None) -> str:
        if not isinstance(v, str):
            raise self.fail(key, v, "must be a string")
        if max_chars is not None and (len(v) > max_chars or not v.isprintable()):
            raise self.fail(key, v, f"must be one line of at most {max_chars} printable characters")
        return v

    def name(self, v: object, key: str) -> str:
        """A name that keys rows and names report files: `limits.NAME_PATTERN`."""
        s = self.string(v, key)
        if not NAME_RE.match(s):
            raise self.fail(key, s, f"must match {NAME_PATTERN}")
        return s

    def table(self, v: object, key: str) -> dict:
        if not isinstance(v, dict):
            raise self.fail(key, v, "must be a table")
        return v

    def steps(self, duration: float, dt: float, max_steps: int = MAX_STEPS) -> int:
        """duration / dt [s / s] as whole steps, at most `max_steps`."""
        if dt > duration:
            raise self.fail("dt", dt, f"must be <= duration ({duration:g})")
        n = duration / dt
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise self.fail("dt", dt, f"must divide duration ({duration:g}) into whole steps")
        if round(n) > max_steps:
            raise self.fail(
                "duration",
                duration,
                f"with dt = {dt:g} s that is {round(n)} steps; at most {max_steps} "
                "(bench run --max-steps N allows more)",
            )
        return round(n)


def read_text_file(path: Path, max_bytes: int, what: str) -> str:
    """The UTF-8 text of `path`, refused (a `ScenarioError` naming it) unless it is a
    regular file of at most `max_bytes`.

    Opened without blocking and checked on the open descriptor, so a FIFO (which would
    wait for a writer forever), a device or a folder is refused before anything is read.
    """
    shown = str(path) if len(str(path)) <= 200 else f"{str(path)[:200]}..."
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ScenarioError.file(shown, f"cannot read: {exc.strerror} ({what})", exc) from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ScenarioError.file(shown, f"is {kind} ({what})", st.st_mode)
    with os.fdopen(fd, "rb") as fh:
        if st.st_size > max_bytes:
            raise ScenarioError.file(
                shown, f"is {st.st_size} bytes; at most {max_bytes} allowed", st.st_size
            )
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise ScenarioError.file(shown, f"cannot read: {exc.strerror}", exc) from None
    if len(data) > max_bytes:  # it grew since the fstat
        raise ScenarioError.file(shown, f"is over {max_bytes} bytes", len(data))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError.file(shown, "not UTF-8 text", exc) from None


def load_toml(text: str, source: str) -> dict:
    """The TOML document of `text`; a `ScenarioError` naming `source` if it is not valid
    TOML, nests too deeply or holds an integer past Python's digit limit."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError.file(source, f"not valid TOML: {exc}", exc) from None
    except RecursionError as exc:
        raise ScenarioError.file(source, "not valid TOML: nested too deeply", exc) from None
    except ValueError as exc:  # an integer past Python's digit limit
        raise ScenarioError.file(source, f"not valid TOML: {exc}".split(";")[0], exc) from None
