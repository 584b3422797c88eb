"""Robot files (TOML): the one module that reads them.

```toml
name = "paper_mm"                  # required, [a-z0-9_]{1,64}: the rows' `robot`
description = "one line"
urdf = "paper_mm.urdf"             # required: a path relative to this file, or
                                   # "erd:<path>" inside example-robot-data's robots/
ee_frame = "ee_link"               # required: the end-effector frame
base = "diff_drive"                # required: diff_drive | holonomic
joints = ["theta1", "theta2"]      # required: controlled joints, URDF tree order
home = [0.2, 0.9]                  # required: one value per joint [rad or m]

[base_limits]                      # required
v_max = 1.0                        # forward speed (holonomic: vx) [m/s]
omega_max = 2.0                    # yaw rate [rad/s]
vy_max = 1.0                       # holonomic only, sideways [m/s]; default v_max

[lock]                             # optional: values of locked joints [rad or m];
torso_lift_joint = 0.15            # the others lock at 0 (or mid-range)
```

Every error is a `RobotFileError`, one line naming the file, the key, the bad value and
what is allowed, as for scenario files.  The joints and frame are checked against the
URDF when the robot is loaded (`robots.model.Robot`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import re
import site
import stat
import sys
import tomllib
from pathlib import Path

from mmbench.robots.errors import RobotFileError
from mmbench.robots.spec import BASE_TYPES, BaseLimits, RobotSpec

__all__ = ["ERD_PREFIX", "MAX_ROBOT_BYTES", "example_robot_data", "read_robot_file"]

ERD_PREFIX = "erd:"  # a URDF inside the example-robot-data wheel
MAX_ROBOT_BYTES = 1 << 20
MAX_JOINTS = 64
MAX_SPEED = 100.0  # base limits (0, 100] [m/s or rad/s]
MAX_POSITION = 1000.0  # |home|, |lock| [rad or m]
NAME_PATTERN = "[a-z0-9_]{1,64}"  # as a scenario's name (bench.limits.NAME_PATTERN)
_NAME_RE = re.compile(rf"\A{NAME_PATTERN}\Z")
_TOP = {"name", "description", "urdf", "ee_frame", "base", "joints", "home", "base_limits", "lock"}
_REQUIRED = _TOP - {"description", "lock"}


def example_robot_data(relative: str) -> Path:
    """Path of a file under example-robot-data's `robots/` folder (the cmeel prefix of the
    wheel); a path that does not exist when the wheel or file is missing."""
    roots: list[Path] = []
    spec = importlib.util.find_spec("cmeel")
    if spec is not None and spec.origin is not None:
        roots.append(Path(spec.origin).resolve().parent.parent / "cmeel.prefix")
    for p in [*site.getsitepackages(), *sys.path]:
        roots.append(Path(p) / "cmeel.prefix")
    for root in roots:
        candidate = root / "share" / "example-robot-data" / "robots" / relative
        if candidate.exists():
            return candidate
    return Path("example-robot-data") / relative


class _Check:
    """Checks for one robot file; each failure names `path`."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str | None, value: object, allowed: str) -> RobotFileError:
        return RobotFileError(self.path, key, value, allowed)

    def string(self, v: object, key: str, max_chars: int = 300) -> str:
        if not isinstance(v, str) or not v or len(v) > max_chars or not v.isprintable():
            raise self.fail(key, v, f"must be one line of 1 to {max_chars} printable characters")
        return v

    def number(self, v: object, key: str, lo: float, hi: float, lo_open: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(key, v, "must be a number")
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        ok = math.isfinite(x) and (lo < x if lo_open else lo <= x) and x <= hi
        if not ok:
            raise self.fail(
                key, v, f"must be a finite number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
            )
        return x

    def table(self, v: object, key: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(v, dict):
            raise self.fail(key, v, "must be a table")
        if allowed:
            for k in v:
                if k not in allowed:
                    known = ", ".join(sorted(allowed))
                    raise self.fail(
                        f"{key}.{k}" if key else k, v[k], f"unknown key (allowed: {known})"
                    )
        for k in sorted(required):
            if k not in v:
                raise self.fail(f"{key}.{k}" if key else k, None, "required key is missing")
        return v


def _read(path: Path) -> bytes:
    shown = str(path)
    try:
        st = path.stat()
    except OSError as exc:
        raise RobotFileError(shown, None, None, f"cannot read: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise RobotFileError(shown, None, None, "is not a regular file (a robot file)")
    if st.st_size > MAX_ROBOT_BYTES:
        too_big = f"is {st.st_size} bytes; at most {MAX_ROBOT_BYTES} allowed"
        raise RobotFileError(shown, None, None, too_big)
    try:
        return path.read_bytes()[: MAX_ROBOT_BYTES + 1]
    except OSError as exc:
        raise RobotFileError(shown, None, None, f"cannot read: {exc.strerror}") from None


def _urdf(c: _Check, v: object, here: Path) -> Path:
    text = c.string(v, "urdf", 1000)
    if text.startswith(ERD_PREFIX):
        path = example_robot_data(text[len(ERD_PREFIX) :])
        if not path.is_file():
            raise c.fail(
                "urdf",
                text,
                "not a file in example-robot-data's robots/ folder "
                "(pip install example-robot-data)",
            )
        return path
    path = (here / text).resolve()
    if not path.is_file():
        raise c.fail(
            "urdf",
            text,
            f"no such file ({path}); a path relative to the robot "
            f"file, or {ERD_PREFIX}<path in example-robot-data>",
        )
    return path


def parse_robot(doc: dict, path: Path, sha256: str = "") -> RobotSpec:
    """The `RobotSpec` of a robot file's TOML document `doc` read from `path`."""
    c = _Check(str(path))
    c.table(doc, "", _TOP, _REQUIRED)
    name = c.string(doc["name"], "name", 64)
    if not _NAME_RE.match(name):
        raise c.fail("name", name, f"must match {NAME_PATTERN}")
    description = c.string(doc.get("description", name), "description")
    base = doc["base"]
    if base not in BASE_TYPES:
        raise c.fail("base", base, f"allowed: {', '.join(BASE_TYPES)}")
    urdf = _urdf(c, doc["urdf"], path.parent)
    ee_frame = c.string(doc["ee_frame"], "ee_frame", 200)
    joints = doc["joints"]
    if not isinstance(joints, list) or not 1 <= len(joints) <= MAX_JOINTS:
        raise c.fail("joints", joints, f"must be a list of 1 to {MAX_JOINTS} joint names")
    names = tuple(c.string(j, f"joints[{i}]", 200) for i, j in enumerate(joints))
    for i, j in enumerate(names):
        if j in names[:i]:
            raise c.fail(f"joints[{i}]", j, "listed twice; each joint once")
    home = doc["home"]
    if not isinstance(home, list) or len(home) != len(names):
        raise c.fail("home", home, f"must be a list of {len(names)} numbers, one per joint")
    home_q = tuple(
        c.number(x, f"home[{i}]", -MAX_POSITION, MAX_POSITION) for i, x in enumerate(home)
    )
    allowed = {"v_max", "omega_max"} | ({"vy_max"} if base == "holonomic" else set())
    bl = c.table(doc["base_limits"], "base_limits", allowed, {"v_max", "omega_max"})
    limits = BaseLimits(
        v_max=c.number(bl["v_max"], "base_limits.v_max", 0.0, MAX_SPEED, lo_open=True),
        omega_max=c.number(bl["omega_max"], "base_limits.omega_max", 0.0, MAX_SPEED, True),
        vy_max=(
            c.number(bl["vy_max"], "base_limits.vy_max", 0.0, MAX_SPEED, True)
            if "vy_max" in bl
            else None
        ),
    )
    lock = c.table(doc.get("lock", {}), "lock", set(), set())
    locked = []
    for j, x in lock.items():
        if j in names:
            raise c.fail(f"lock.{j}", x, "a controlled joint (in joints) cannot be locked")
        locked.append((j, c.number(x, f"lock.{j}", -MAX_POSITION, MAX_POSITION)))
    return RobotSpec(
        name=name,
        urdf=urdf,
        ee_frame=ee_frame,
        base=base,
        joints=names,
        home=home_q,
        base_limits=limits,
        locked=tuple(locked),
        description=description,
        source=path,
        sha256=sha256,
    )


def read_robot_file(path: Path | str) -> RobotSpec:
    """Read and validate the robot file at `path`; `RobotFileError` (one line) if it
    cannot be read or does not validate."""
    path = Path(path)
    data = _read(path)
    shown = str(path)
    if len(data) > MAX_ROBOT_BYTES:
        raise RobotFileError(shown, None, None, f"is over {MAX_ROBOT_BYTES} bytes")
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise RobotFileError(shown, None, None, "not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(shown, None, None, f"not valid TOML: {exc}") from None
    except (RecursionError, ValueError) as exc:
        raise RobotFileError(shown, None, None, f"not valid TOML: {exc}") from None
    return parse_robot(doc, path.resolve(), hashlib.sha256(data).hexdigest())
