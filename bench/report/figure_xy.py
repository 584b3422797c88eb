"""The report's X-Y figures: the end-effector paths seen from above with each obstacle's
detection sphere (a moving one at its closest approach, its track dashed), the inset
that enlarges the closest pass, and a note where a scenario has no geometry to draw.
Used by the comparison figures (`figures`) and the paper's figure set
(`run_figures`).
"""

from __future__ import annotations

from typing import cast

import matplotlib

matplotlib.use("Agg")  # before anything imports pyplot; we use Figure objects directly

import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from mmbench.bench.report.styles import RunTrace, Style, _legend_name  # noqa: E402
from mmbench.bench.scenario.model import Scenario  # noqa: E402
from mmbench.bench.scenario.obstacles import Obstacle  # noqa: E402
from mmbench.bench.store import traces  # noqa: E402


def _closest_centre(o: Obstacle, runs: list[RunTrace] | None) -> tuple[np.ndarray, list]:
    """Where a moving obstacle's centre [m] is at the first drawn run's closest approach
    (its start without one), and each run's (label, centre) at its own."""
    at: list[tuple[str, np.ndarray]] = []
    for r in runs or []:
        if r.trace is None or len(r.trace) < 2:
            continue
        t = r.trace[traces.TIME].to_numpy()
        c = o.positions(t)
        k = int(np.argmin(np.linalg.norm(r.trace[list(traces.EE)].to_numpy() - c, axis=1)))
        at.append((r.label, c[k]))
    return (at[0][1] if at else np.asarray(o.center)), at


def _draw_obstacles_xy(
    ax: Axes,
    scenario: Scenario | None,
    runs: list[RunTrace] | None = None,
    st: dict[str, Style] | None = None,
) -> None:
    """The obstacles; a moving one as its swept track, drawn at its position at the
    closest approach of the first run (of each other run: an x in the run's colour)."""
    if scenario is None:
        return
    tracked = False
    for i, o in enumerate(scenario.obstacles):
        first = i == 0
        centre = np.asarray(o.center)
        if o.moving:
            track = o.positions(np.linspace(0.0, scenario.duration, 200))
            ax.plot(
                track[:, 0],
                track[:, 1],
                color="0.4",
                ls="-.",
                lw=1,
                label=None if tracked else "obstacle's track (drawn at closest approach)",
            )
            tracked = True
            centre, at = _closest_centre(o, runs)
            for label, c in at[1:]:
                colour = st[label].colour if st and label in st else "0.3"
                ax.plot(c[0], c[1], "x", color=colour, ms=6)
        xy = cast(tuple[float, float], centre[:2])  # (x, y) as an array: Circle takes it
        ax.add_patch(
            Circle(
                xy,
                o.radius,
                color="0.55",
                alpha=0.45,
                lw=0,
                label="obstacle $R_o$" if first else None,
            )
        )
        ax.add_patch(
            Circle(
                xy,
                scenario.detection_radius(o),
                fill=False,
                ls="--",
                color="0.3",
                lw=1,
                label="detection $R_d = R_o + R_E$" if first else None,
            )
        )


def _no_geometry_note(ax: Axes, scenario: Scenario | None) -> None:
    if scenario is None:
        ax.text(
            0.02,
            0.02,
            "no recorded scenario: obstacles not drawn",
            transform=ax.transAxes,
            fontsize=8,
            color="tab:red",
        )


def _draw_paths_xy(ax: Axes, runs: list[RunTrace], st: dict[str, Style], legend: bool) -> None:
    ref_drawn = False
    for r in runs:
        if r.trace is None or r.trace.empty:
            continue
        tr = r.trace
        if not ref_drawn:
            ax.plot(tr[traces.REF[0]], tr[traces.REF[1]], color="k", ls=":", lw=1.5)
            ref_drawn = True
        s = st[r.label]
        ax.plot(
            tr[traces.EE[0]],
            tr[traces.EE[1]],
            color=s.colour,
            ls="-",
            lw=s.width,
            label=_legend_name(r) if legend else None,
        )
        ax.plot(
            tr[traces.BASE[0]], tr[traces.BASE[1]], color=s.colour, ls="--", lw=0.6 * s.width + 0.3
        )


def _obstacle_inset(
    ax: Axes, runs: list[RunTrace], st: dict[str, Style], scenario: Scenario | None
) -> None:
    """A zoom on the obstacles when they are small against the whole path."""
    if scenario is None or not scenario.obstacles:
        return
    centres = [
        _closest_centre(o, runs)[0][:2] if o.moving else np.asarray(o.center[:2])
        for o in scenario.obstacles
    ]
    lo = np.min(
        [
            c - scenario.detection_radius(o)
            for c, o in zip(centres, scenario.obstacles, strict=True)
        ],
        axis=0,
    )
    hi = np.max(
        [
            c + scenario.detection_radius(o)
            for c, o in zip(centres, scenario.obstacles, strict=True)
        ],
        axis=0,
    )
    pad = 0.3 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    x0, x1 = ax.dataLim.intervalx
    y0, y1 = ax.dataLim.intervaly
    if float(np.max(hi - lo)) > 0.4 * max(x1 - x0, y1 - y0):
        return  # the obstacles fill the plot already
    # lifted off the bottom edge and clear of the left one: its tick labels then fall
    # inside the main axes, not onto the main axis's own
    inset = ax.inset_axes((0.56, 0.1, 0.4, 0.4))
    _draw_paths_xy(inset, runs, st, False)
    _draw_obstacles_xy(inset, scenario, runs, st)
    half = 0.5 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    inset.set_xlim(mid[0] - half, mid[0] + half)
    inset.set_ylim(mid[1] - half, mid[1] + half)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=6)
    inset.set_title("zoom on the obstacles", fontsize=7)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def xy_panel(
    ax: Axes,
    runs: list[RunTrace],
    st: dict[str, Style],
    scenario: Scenario | None,
    legend_methods: bool = False,
) -> None:
    _draw_paths_xy(ax, runs, st, legend_methods)
    _draw_obstacles_xy(ax, scenario, runs, st)
    _no_geometry_note(ax, scenario)
    ax.set_aspect("equal", adjustable="datalim")
    _obstacle_inset(ax, runs, st, scenario)
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.set_title("X-Y paths: end-effector (solid), platform (dashed)")
    ax.grid(True, alpha=0.3)
    proxies = [
        Line2D([], [], color="k", ls=":", label="reference"),
        Line2D([], [], color="0.3", ls="-", label="end-effector"),
        Line2D([], [], color="0.3", ls="--", label="platform (axle midpoint)"),
    ]
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + proxies, fontsize=8, loc="best")
