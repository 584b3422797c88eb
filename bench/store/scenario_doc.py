"""The `scenario_doc` column: a copy of the resolved scenario a run used, as compact JSON
with the scenario file's keys, so that the report draws what was run without reading any
scenario file (which may have changed or gone since).

`to_doc(sc)` writes it, `from_doc(text)` turns it back into an equal `Scenario`.
A row written before the column existed has it empty: the report then draws no obstacles
and says so, and no scenario file is read in its place.  An obstacle's `velocity` or
`path` and the `[plant]` table appear only when given (so the doc of a scenario without
them is what it was before they existed).
"""

from __future__ import annotations

import dataclasses
import json
from functools import cache
from typing import Any

from mmbench.bench.errors import ResultsError
from mmbench.bench.scenario.model import (
    Initial,
    Noise,
    Obstacle,
    Scenario,
    Success,
)
from mmbench.bench.scenario.plant_spec import PlantMismatch
from mmbench.bench.scenario.trajectory import Circle, Line, Reference, Waypoints

_KINDS: dict[str, type] = {"line": Line, "circle": Circle, "waypoints": Waypoints}


def to_doc(sc: Scenario) -> str:
    """The scenario as compact JSON (floats exact: JSON keeps Python's repr)."""
    ref = sc.reference
    kind = next(k for k, cls in _KINDS.items() if isinstance(ref.path, cls))
    doc: dict[str, Any] = {
        "name": sc.name,
        "description": sc.description,
        "robot": sc.robot,
        "duration": sc.duration,
        "dt": sc.dt,
        "trajectory": {"kind": kind, "timing": ref.timing, **dataclasses.asdict(ref.path)},
        "obstacles": [
            {k: v for k, v in dataclasses.asdict(o).items() if v is not None} for o in sc.obstacles
        ],
        "safety": {"ee_radius": sc.ee_radius},
        "success": dataclasses.asdict(sc.success),
        "noise": dataclasses.asdict(sc.noise),
    }
    if sc.initial is not None:
        doc["initial"] = dataclasses.asdict(sc.initial)
    if not sc.plant.exact:
        doc["plant"] = dataclasses.asdict(sc.plant)
    return json.dumps(doc, separators=(",", ":"))


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _make(cls: type, fields: dict[str, Any]) -> Any:
    return cls(**{k: _tuples(v) for k, v in fields.items()})


def from_doc(text: str, source: str = "", sha256: str = "") -> Scenario:
    """The `Scenario` of a `to_doc` text; `ResultsError` if it is not one."""
    try:
        doc = json.loads(text)
        traj = dict(doc["trajectory"])
        kind, timing = traj.pop("kind"), traj.pop("timing")
        return Scenario(
            name=doc["name"],
            description=doc["description"],
            robot=doc["robot"],
            duration=float(doc["duration"]),
            dt=float(doc["dt"]),
            reference=Reference(_make(_KINDS[kind], traj), float(doc["duration"]), timing),
            obstacles=tuple(_make(Obstacle, o) for o in doc["obstacles"]),
            ee_radius=float(doc["safety"]["ee_radius"]),
            initial=_make(Initial, doc["initial"]) if "initial" in doc else None,
            success=_make(Success, doc["success"]),
            noise=_make(Noise, doc["noise"]),
            plant=_make(PlantMismatch, doc.get("plant", {})),
            source=source,
            sha256=sha256,
        )
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ResultsError(f"scenario_doc is not a scenario: {type(exc).__name__}: {exc}") from None


@cache
def doc_robot(text: str) -> str | None:
    """The scenario's own robot named in a doc (None for an empty or unreadable one): a
    run on another robot is a `--robot` variant."""
    if not text:
        return None
    try:
        robot = json.loads(text).get("robot")
    except (ValueError, AttributeError):
        return None
    return robot if isinstance(robot, str) else None
