"""The scenario-file grammar as hypothesis strategies, for tests/system/test_fuzz.py.

`scenario_docs()` draws valid scenario documents (dicts, as tomllib would return them)
from the scenario-file grammar (docs/scenarios.md) within bench/limits.py; `dump` writes one as TOML text.  A
document's values are addressed by paths (tuples of keys and indices); `dotted(path)`
is how a `ScenarioError` names that key.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

from hypothesis import strategies as st

from mmbench.bench.limits import SCENARIO_BOUNDS, Bound
from mmbench.bench.scenario.success import Success
from mmbench.bench.scenario.trajectory import TIMINGS
from mmbench.robots import ROBOTS

Path = tuple[str | int, ...]

# the keys each table must have (removing one is an error naming it)
REQUIRED = {
    (): ("name", "robot", "duration", "dt", "trajectory"),
    ("trajectory",): ("kind",),
    ("trajectory", "line"): ("start", "end"),
    ("trajectory", "circle"): ("center", "radius"),
    ("trajectory", "waypoints"): ("points",),
    ("obstacles",): ("center", "radius"),
    ("initial",): ("base", "arm"),
}

_SUCCESS_BOUND = {"min_obstacle_distance_m": "distance", "diverge_error_m": "diverge"}


def bound_of(path: Path) -> Bound | None:
    """The documented range of the number at `path`, or None if it is no number."""
    names = [p for p in path if isinstance(p, str)]
    last = names[-1] if names else ""
    table = names[0] if names else ""
    if table in ("duration", "dt"):
        return SCENARIO_BOUNDS[table]
    if last in ("start", "end", "center", "points"):
        return SCENARIO_BOUNDS["coordinate"] if isinstance(path[-1], int) else None
    simple = {
        "radius": "radius",
        "start_angle": "angle",
        "turns": "turns",
        "ee_radius": "ee_radius",
    }
    if last in simple:
        return SCENARIO_BOUNDS[simple[last]]
    if table == "initial" and isinstance(path[-1], int):
        return SCENARIO_BOUNDS["pose" if last == "base" else "joint"]
    if table == "success":
        return SCENARIO_BOUNDS[_SUCCESS_BOUND.get(last, "threshold")]
    if table == "noise":
        return SCENARIO_BOUNDS["noise"]
    if table == "plant" and len(path) == 2:
        return SCENARIO_BOUNDS[f"plant.{last}"]
    if last == "velocity" and isinstance(path[-1], int):
        return SCENARIO_BOUNDS["velocity"]
    if last == "path" and isinstance(path[-1], int) and isinstance(path[-2], int):
        return SCENARIO_BOUNDS["path_time" if path[-1] == 0 else "coordinate"]
    return None


def dotted(path: Path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def leaves(doc: Any, path: Path = ()) -> Iterator[tuple[Path, Any]]:
    """Every value in `doc` with its path, tables and lists included (before their items)."""
    if path:
        yield path, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from leaves(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from leaves(v, (*path, i))


def get(doc: Any, path: Path) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def replaced(doc: dict, path: Path, value: Any) -> dict:
    """A deep copy of `doc` with the value at `path` replaced."""
    new = json.loads(json.dumps(doc, allow_nan=True))
    get(new, path[:-1])[path[-1]] = value
    return new


def removed(doc: dict, path: Path) -> dict:
    new = json.loads(json.dumps(doc, allow_nan=True))
    del get(new, path[:-1])[path[-1]]
    return new


def renamed(doc: dict, path: Path, new_name: str) -> dict:
    new = json.loads(json.dumps(doc, allow_nan=True))
    table = get(new, path[:-1])
    items = [(new_name if k == path[-1] else k, v) for k, v in table.items()]
    table.clear()
    table.update(items)
    return new


def required_paths(doc: dict) -> list[Path]:
    """The paths of the required keys the document has."""
    out: list[Path] = [(k,) for k in REQUIRED[()]]
    traj = doc["trajectory"]
    out += [("trajectory", "kind")]
    out += [("trajectory", k) for k in REQUIRED[("trajectory", traj["kind"])]]
    for i, o in enumerate(doc.get("obstacles", [])):
        # a path gives the centre: removing the path is an error at `center` instead
        keys = ("radius",) if "path" in o else REQUIRED[("obstacles",)]
        out += [("obstacles", i, k) for k in keys]
    if "initial" in doc:
        out += [("initial", k) for k in REQUIRED[("initial",)]]
    return out


# --- TOML text -----------------------------------------------------------------------


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dump(doc: dict) -> str:
    """TOML text of `doc`: scalars first, then [tables] and [[arrays of tables]]."""
    lines = [
        f"{k} = {toml_value(v)}"
        for k, v in doc.items()
        if not (isinstance(v, dict) or _is_table_array(v))
    ]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{k}]]"] + [f"{kk} = {toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


# --- valid documents -----------------------------------------------------------------


def _num(b: Bound, lo: float | None = None, hi: float | None = None) -> st.SearchStrategy[float]:
    lo = b.lo if lo is None else lo
    return st.floats(
        lo, b.hi if hi is None else hi, exclude_min=b.lo_open and lo == b.lo, allow_nan=False
    )


coordinate = _num(SCENARIO_BOUNDS["coordinate"])
point = st.lists(coordinate, min_size=3, max_size=3)
radius = _num(SCENARIO_BOUNDS["radius"], lo=1e-3)


@st.composite
def obstacles(draw: st.DrawFn) -> dict:
    """A sphere: standing, moving at a velocity, or along a timed path."""
    kind = draw(st.sampled_from(("standing", "velocity", "path")))
    if kind == "path":
        times = draw(
            st.lists(_num(SCENARIO_BOUNDS["path_time"]), min_size=2, max_size=4, unique=True).map(
                sorted
            )
        )
        return {"radius": draw(radius), "path": [[t, *draw(point)] for t in times]}
    o = {"center": draw(point), "radius": draw(radius)}
    if kind == "velocity":
        o["velocity"] = draw(st.lists(_num(SCENARIO_BOUNDS["velocity"]), min_size=3, max_size=3))
    return o


def _starts(doc: dict) -> list[list[float]]:
    """Where the start pose puts the end-effector: the trajectory's start, and with
    [initial] that pose's end-effector (by the robot's kinematics)."""
    t = doc["trajectory"]
    if t["kind"] == "line":
        out = [t["start"]]
    elif t["kind"] == "circle":
        a, (cx, cy, cz) = t.get("start_angle", 0.0), t["center"]
        out = [[cx + t["radius"] * math.cos(a), cy + t["radius"] * math.sin(a), cz]]
    else:
        out = [t["points"][0]]
    if "initial" in doc:
        from mmbench.robots.model import load_robot

        robot = load_robot(doc["robot"])
        ini = doc["initial"]
        out.append(list(robot.ee_position(robot.state(ini["base"], ini["arm"]))))
    return out


def clear_of_the_start(doc: dict, o: dict) -> bool:
    """The sphere at t = 0 leaves the start's end-effector outside R_o + R_E (with a
    margin for rounding): a valid document's obstacles do."""
    c = o["path"][0][1:] if "path" in o else o["center"]
    r_e = doc.get("safety", {}).get("ee_radius", 0.1)
    return all(
        math.dist(p, c) - o["radius"] > r_e + 1e-6 * (1 + max(map(abs, c))) for p in _starts(doc)
    )


@st.composite
def trajectories(draw: st.DrawFn) -> dict:
    kind = draw(st.sampled_from(("line", "circle", "waypoints")))
    t: dict[str, Any] = {"kind": kind}
    if kind == "line":
        t["start"] = draw(point)
        t["end"] = draw(point.filter(lambda p: p != t["start"]))
    elif kind == "circle":
        t["center"], t["radius"] = draw(point), draw(radius)
        if draw(st.booleans()):
            t["start_angle"] = draw(_num(SCENARIO_BOUNDS["angle"]))
        if draw(st.booleans()):
            t["turns"] = draw(_num(SCENARIO_BOUNDS["turns"], lo=1e-3))
    else:
        t["points"] = draw(
            st.lists(point, min_size=2, max_size=6).filter(lambda ps: any(p != ps[0] for p in ps))
        )
    if draw(st.booleans()):
        t["timing"] = draw(st.sampled_from(TIMINGS))
    return t


@st.composite
def scenario_docs(draw: st.DrawFn) -> dict:
    """A valid scenario document: every key within its documented range."""
    robot = draw(st.sampled_from(sorted(ROBOTS)))
    dt = draw(st.sampled_from((0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0)))
    steps = draw(st.integers(1, 3000))
    doc: dict[str, Any] = {
        "name": draw(st.from_regex(r"\A[a-z0-9_]{1,64}\Z")),
        "robot": robot,
        "duration": steps * dt,
        "dt": dt,
    }
    if draw(st.booleans()):
        doc["description"] = draw(st.from_regex(r"\A[ -~]{0,80}\Z"))
    doc["trajectory"] = draw(trajectories())
    spheres = draw(st.lists(obstacles(), max_size=3))
    if draw(st.booleans()):
        doc["safety"] = {"ee_radius": draw(_num(SCENARIO_BOUNDS["ee_radius"]))}
    if draw(st.booleans()):
        n_arm = len(ROBOTS[robot].joints)
        pose = _num(SCENARIO_BOUNDS["pose"])
        joint = _num(SCENARIO_BOUNDS["joint"])
        doc["initial"] = {
            "base": draw(st.lists(pose, min_size=3, max_size=3)),
            "arm": draw(st.lists(joint, min_size=n_arm, max_size=n_arm)),
        }
    fields = sorted(Success.__dataclass_fields__)
    chosen = draw(st.lists(st.sampled_from(fields), unique=True, max_size=3))
    if chosen:
        doc["success"] = {
            k: draw(
                _num(
                    SCENARIO_BOUNDS[_SUCCESS_BOUND.get(k, "threshold")],
                    lo=None if k != "diverge_error_m" else 1e-3,
                )
            )
            for k in chosen
        }
    noise = draw(
        st.lists(st.sampled_from(("base_xy_m", "heading_rad", "joints")), unique=True, max_size=3)
    )
    if noise:
        doc["noise"] = {k: draw(_num(SCENARIO_BOUNDS["noise"])) for k in noise}
    plant = draw(st.lists(st.sampled_from(PLANT_KEYS), unique=True, max_size=3))
    if plant:
        doc["plant"] = {k: draw(_plant_value(k)) for k in plant}
    # the obstacles last: those that would start on the end-effector are not valid
    spheres = [o for o in spheres if clear_of_the_start(doc, o)]
    if spheres:
        doc["obstacles"] = spheres
    return doc


PLANT_KEYS = ("base_speed_scale", "delay_steps", "slip_std", "substeps", "yaw_rate_scale")


def _plant_value(key: str) -> st.SearchStrategy[Any]:
    b = SCENARIO_BOUNDS[f"plant.{key}"]
    if key in ("delay_steps", "substeps"):
        return st.integers(int(b.lo), int(b.hi))
    return _num(b, lo=1e-3 if b.lo_open else None)


def outside(b: Bound) -> st.SearchStrategy[Any]:
    """Values the range `b` refuses: NaN, infinities, an integer too big for a float,
    just past either end, and zero where the lower end is excluded."""
    bad: list[Any] = [math.nan, math.inf, -math.inf, 10**400, -(10**400), b.hi * 10 + 1, b.lo - 1.0]
    if b.lo_open:
        bad += [b.lo, b.lo - 1e-9]
    if b.lo >= 0:
        bad += [-1.0, -1e-12 if not b.lo_open else -1.0]
    return st.sampled_from(bad)
