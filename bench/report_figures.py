"""The report's PNG figures (matplotlib, Agg, no pyplot state).

Two kinds: comparison figures (per scenario, every method overlaid: tracking error over
time, X-Y paths with the obstacles, step-time distribution; and the step-time
distribution over all scenarios), and the paper's figure set for one run (desired and
measured x, y, z with the error; the X-Y plot of end-effector and platform; the joint
angles and the heading over time; a 3-D view with the obstacle spheres).

A method keeps one colour in every figure: the colour is fixed by the method's place in
the sorted registry, not by which methods a report happens to contain.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before anything imports pyplot; we use Figure objects directly

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from mmbench.bench.scenario import Scenario  # noqa: E402

DPI = 100
from mmbench.bench.metrics import WARMUP_STEPS  # noqa: E402

_LINESTYLES = ("-", "--", "-.", ":")


def method_colours(extra: list[str] | None = None) -> dict[str, tuple[float, ...]]:
    """method -> RGBA colour: registry methods by their sorted position in `tab10`,
    other methods (in runs.csv but no longer registered) after them, in sorted order."""
    from mmbench.methods.registry import METHODS

    names = sorted(METHODS)
    names += sorted(set(extra or []) - set(names))
    tab = colormaps["tab10"].colors + colormaps["Dark2"].colors  # type: ignore[attr-defined]
    return {n: tuple(tab[i % len(tab)]) for i, n in enumerate(names)}


@dataclass(frozen=True)
class RunTrace:
    """One run as the figures need it.  `trace` is None when its file is missing."""

    label: str
    method: str
    scenario: str
    status: str
    dt: float
    trace: pd.DataFrame | None


@dataclass(frozen=True)
class Style:
    """A label's line: its method's colour, a line style per variant of the method, and
    a width that shrinks along the sorted labels so that identical paths stay visible
    (a thinner line on top of a thicker one)."""

    colour: tuple[float, ...]
    linestyle: str
    width: float


def styles(runs: list[RunTrace], colours: dict[str, tuple[float, ...]]) -> dict[str, Style]:
    """label -> style: the method's colour, and a line style per variant of a method."""
    out: dict[str, Style] = {}
    seen: dict[str, int] = {}
    for n, (label, method) in enumerate(sorted({(r.label, r.method) for r in runs})):
        i = seen.get(method, 0)
        seen[method] = i + 1
        colour = colours.get(method, (0.5, 0.5, 0.5, 1.0))
        out[label] = Style(colour, _LINESTYLES[i % len(_LINESTYLES)], max(0.7, 2.6 - 0.3 * n))
    return out


def _legend_name(r: RunTrace) -> str:
    return r.label if r.status == "ok" else f"{r.label} ({r.status})"


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _draw_obstacles_xy(ax: Axes, scenario: Scenario | None) -> None:
    if scenario is None:
        return
    for i, o in enumerate(scenario.obstacles):
        first = i == 0
        ax.add_patch(Circle(o.center[:2], o.radius, color="0.55", alpha=0.45, lw=0,
                            label="obstacle $R_o$" if first else None))  # fmt: skip
        ax.add_patch(Circle(o.center[:2], scenario.detection_radius(o), fill=False, ls="--",
                            color="0.3", lw=1, label="detection $R_d = R_o + R_E$" if first else None))  # fmt: skip


def _no_geometry_note(ax: Axes, scenario: Scenario | None) -> None:
    if scenario is None:
        ax.text(0.02, 0.02, "scenario file not loadable: obstacles not drawn", transform=ax.transAxes,
                fontsize=8, color="tab:red")  # fmt: skip


def _steps_times(trace: pd.DataFrame) -> np.ndarray:
    t = trace["step_time_us"].to_numpy(dtype=float)[1:]  # row 0 is t = 0, no command
    t = t[WARMUP_STEPS:] if t.size > WARMUP_STEPS else t
    return t[np.isfinite(t) & (t > 0)]


# --- comparison figures ------------------------------------------------------------


def _error_panel(ax: Axes, runs: list[RunTrace], st: dict[str, Style]) -> None:
    for r in runs:
        if r.trace is None or len(r.trace) < 2:
            continue
        t = r.trace["t_s"].to_numpy()[1:]
        e = r.trace["error_m"].to_numpy()[1:] * 1e3
        e = np.where(e > 0, e, np.nan)  # log axis: an exact zero has no place on it
        s = st[r.label]
        ax.plot(t, e, color=s.colour, ls=s.linestyle, lw=s.width, label=_legend_name(r))
        if r.status != "ok":
            ax.plot(t[-1:], e[-1:], "x", color=s.colour, ms=9, mew=2)
    undrawn = [_legend_name(r) + (" (no trace)" if r.trace is None else " (no step)")
               for r in runs if r.trace is None or len(r.trace) < 2]  # fmt: skip
    if undrawn:
        ax.text(0.01, 0.01, "not drawn: " + ", ".join(undrawn), transform=ax.transAxes,
                fontsize=7, color="0.3", va="bottom")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tracking error |p_EE - p_ref| [mm]")
    ax.set_title("tracking error over time (x: run ended early)")
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=8)


def _draw_paths_xy(ax: Axes, runs: list[RunTrace], st: dict[str, Style], legend: bool) -> None:
    ref_drawn = False
    for r in runs:
        if r.trace is None or r.trace.empty:
            continue
        tr = r.trace
        if not ref_drawn:
            ax.plot(tr["ref_x"], tr["ref_y"], color="k", ls=":", lw=1.5)
            ref_drawn = True
        s = st[r.label]
        ax.plot(tr["ee_x"], tr["ee_y"], color=s.colour, ls="-", lw=s.width,
                label=_legend_name(r) if legend else None)  # fmt: skip
        ax.plot(tr["base_x"], tr["base_y"], color=s.colour, ls="--", lw=0.6 * s.width + 0.3)


def _obstacle_inset(
    ax: Axes, runs: list[RunTrace], st: dict[str, Style], scenario: Scenario | None
) -> None:
    """A zoom on the obstacles when they are small against the whole path."""
    if scenario is None or not scenario.obstacles:
        return
    lo = np.min(
        [np.asarray(o.center[:2]) - scenario.detection_radius(o) for o in scenario.obstacles],
        axis=0,
    )
    hi = np.max(
        [np.asarray(o.center[:2]) + scenario.detection_radius(o) for o in scenario.obstacles],
        axis=0,
    )
    pad = 0.3 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    x0, x1 = ax.dataLim.intervalx
    y0, y1 = ax.dataLim.intervaly
    if float(np.max(hi - lo)) > 0.4 * max(x1 - x0, y1 - y0):
        return  # the obstacles fill the plot already
    inset = ax.inset_axes((0.58, 0.03, 0.4, 0.4))
    _draw_paths_xy(inset, runs, st, False)
    _draw_obstacles_xy(inset, scenario)
    half = 0.5 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    inset.set_xlim(mid[0] - half, mid[0] + half)
    inset.set_ylim(mid[1] - half, mid[1] + half)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=6)
    inset.set_title("zoom on the obstacles", fontsize=7)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def _xy_panel(ax: Axes, runs: list[RunTrace], st: dict[str, Style], scenario: Scenario | None,
              legend_methods: bool = False) -> None:  # fmt: skip
    _draw_paths_xy(ax, runs, st, legend_methods)
    _draw_obstacles_xy(ax, scenario)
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


def _step_time_panel(ax: Axes, runs: list[RunTrace], st: dict[str, Style], deadline_us: float | None,
                     title: str) -> None:  # fmt: skip
    labels = sorted({r.label for r in runs})
    data: dict[str, list[np.ndarray]] = {lab: [] for lab in labels}
    for r in runs:
        if r.trace is not None:
            data[r.label].append(_steps_times(r.trace))
    pooled = {lab: np.concatenate(v) if v else np.array([]) for lab, v in data.items()}
    pos = [i for i, lab in enumerate(labels, start=1) if pooled[lab].size]
    if pos:
        bp = ax.boxplot([pooled[labels[i - 1]] for i in pos], positions=pos, whis=(5, 95),
                        showfliers=False, patch_artist=True, widths=0.6)  # fmt: skip
        for patch, i in zip(bp["boxes"], pos, strict=True):
            patch.set_facecolor(st[labels[i - 1]].colour)
            patch.set_alpha(0.7)
        for line in bp["medians"]:
            line.set_color("k")
    for i, lab in enumerate(labels, start=1):
        if not pooled[lab].size:
            why = "no steps" if data[lab] else "no trace"
            ax.text(i, 0.5, why, transform=ax.get_xaxis_transform(), ha="center", fontsize=8)
    if deadline_us is not None:
        ax.axhline(
            deadline_us, color="tab:red", ls=":", lw=1.2, label=f"deadline dt = {deadline_us:g} us"
        )
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xticks(range(1, len(labels) + 1))
    ax.set_xticklabels(labels, rotation=25, ha="right", fontsize=8)
    ax.set_xlim(0.4, len(labels) + 0.6)
    ax.set_yscale("log")
    ax.set_ylabel("method.step wall time [us]")
    ax.set_title(title + "\nbox 25-75 %, whiskers 5-95 %, line: median", fontsize=10)
    ax.grid(True, axis="y", which="both", alpha=0.3)


def comparison_figure(scenario_name: str, runs: list[RunTrace], scenario: Scenario | None,
                      colours: dict[str, tuple[float, ...]], path: Path) -> Path:  # fmt: skip
    """Every method on one scenario: error over time (log), X-Y paths with the obstacles,
    step-time distribution (log)."""
    st = styles(runs, colours)
    fig = Figure(figsize=(17, 5.2), layout="constrained")
    a, b, c = fig.subplots(1, 3, width_ratios=[1.2, 1.0, 0.8])
    _error_panel(a, runs, st)
    _xy_panel(b, runs, st, scenario)
    dts = {r.dt for r in runs}
    deadline = dts.pop() * 1e6 if len(dts) == 1 else None
    _step_time_panel(c, runs, st, deadline, "step time per method (log scale)")
    fig.suptitle(f"scenario {scenario_name}: all methods compared", fontsize=13)
    return _save(fig, path)


def step_time_figure(
    runs: list[RunTrace], colours: dict[str, tuple[float, ...]], path: Path
) -> Path:
    """Step-time distribution per method, all scenarios pooled."""
    st = styles(runs, colours)
    fig = Figure(figsize=(max(6.0, 1.1 * len(st) + 2), 4.5), layout="constrained")
    ax = fig.subplots()
    dts = {r.dt for r in runs}
    deadline = dts.pop() * 1e6 if len(dts) == 1 else None
    n_sc = len({r.scenario for r in runs})
    _step_time_panel(ax, runs, st, deadline,
                     f"step time per method over {n_sc} scenario(s), warm-up excluded (log scale)")  # fmt: skip
    return _save(fig, path)


# --- the paper's figure set for one run ------------------------------------------------


def _need_trace(r: RunTrace) -> pd.DataFrame:
    if r.trace is None or r.trace.empty:
        raise ValueError(f"run {r.label} on {r.scenario} has no trace to plot")
    return r.trace


def _title(r: RunTrace, what: str) -> str:
    status = "" if r.status == "ok" else f" [{r.status}]"
    return f"{r.label} on {r.scenario}{status}: {what}"


def run_xyz_figure(r: RunTrace, path: Path) -> Path:
    """Desired and measured x, y, z over time and the error per axis (paper figs 7-9, 17-19)."""
    tr = _need_trace(r)
    fig = Figure(figsize=(12, 8), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    t = tr["t_s"]
    for i, a in enumerate("xyz"):
        ax = axes[i, 0]
        ax.plot(t, tr[f"ref_{a}"], color="k", ls="--", lw=1.3, label=f"desired {a}")
        ax.plot(t, tr[f"ee_{a}"], color="tab:blue", lw=1.2, label=f"measured {a}")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.set_title(f"desired and measured {a} (world frame)", fontsize=10)
        ex = axes[i, 1]
        ex.plot(t, (tr[f"ee_{a}"] - tr[f"ref_{a}"]) * 1e3, color="tab:red", lw=1.1)
        ex.axhline(0.0, color="0.5", lw=0.8)
        ex.set_ylabel(f"error {a} - {a}_d [mm]")
        ex.grid(True, alpha=0.3)
        ex.set_title(f"resulting error in {a}", fontsize=10)
    axes[2, 0].set_xlabel("time t [s]")
    axes[2, 1].set_xlabel("time t [s]")
    fig.suptitle(_title(r, "desired vs measured end-effector position"), fontsize=12)
    return _save(fig, path)


def run_xy_figure(r: RunTrace, scenario: Scenario | None, colours: dict[str, tuple[float, ...]],
                  path: Path) -> Path:  # fmt: skip
    """X-Y plot of end-effector and platform (paper figs 10, 20, 25)."""
    fig = Figure(figsize=(6.5, 6), layout="constrained")
    ax = fig.subplots()
    st = {r.label: Style(colours.get(r.method, (0.5, 0.5, 0.5, 1.0)), "-", 1.5)}
    _xy_panel(ax, [r], st, scenario, legend_methods=True)
    ax.set_title(_title(r, "X-Y paths of end-effector and platform"), fontsize=10)
    return _save(fig, path)


def run_joints_figure(r: RunTrace, path: Path) -> Path:
    """Arm joint angles and platform heading over time (paper figs 11-14, 21-24)."""
    tr = _need_trace(r)
    cols = [c for c in tr.columns if c.startswith("q_")] + ["base_phi"]
    n = len(cols)
    ncols = 2
    nrows = (n + 1) // ncols
    fig = Figure(figsize=(11, 2.6 * nrows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True)).ravel()
    for ax, c in zip(axes, cols, strict=False):
        name = "phi (platform heading)" if c == "base_phi" else c[2:]
        ax.plot(tr["t_s"], tr[c], color="tab:blue", lw=1.2)
        ax.set_ylabel(f"{name} [rad]")
        ax.set_title(f"angular trajectory {name}", fontsize=10)
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[max(0, n - ncols) : n]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(_title(r, "joint angles and heading over time"), fontsize=12)
    return _save(fig, path)


def run_3d_figure(r: RunTrace, scenario: Scenario | None, path: Path) -> Path:
    """3-D view: reference, end-effector and platform paths and the obstacle spheres
    (paper figs 15-16, 26)."""
    tr = _need_trace(r)
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot(tr["ref_x"], tr["ref_y"], tr["ref_z"], color="k", ls=":", lw=1.5, label="reference")
    ax.plot(tr["ee_x"], tr["ee_y"], tr["ee_z"], color="tab:blue", lw=1.5, label="end-effector")
    ax.plot(tr["base_x"], tr["base_y"], np.zeros(len(tr)), color="tab:orange", ls="--", lw=1.2,
            label="platform (on the ground)")  # fmt: skip
    if scenario is not None:
        u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
        for i, o in enumerate(scenario.obstacles):
            cx, cy, cz = o.center
            for rad, kw in ((o.radius, {"color": "0.45", "alpha": 0.5}),
                            (scenario.detection_radius(o), {"color": "0.6", "alpha": 0.12})):  # fmt: skip
                ax.plot_surface(cx + rad * np.cos(u) * np.sin(v), cy + rad * np.sin(u) * np.sin(v),
                                cz + rad * np.cos(v), linewidth=0, **kw)  # fmt: skip
            if i == 0:
                ax.plot(
                    [], [], color="0.45", lw=6, alpha=0.5, label="obstacle $R_o$ (and $R_d$, faint)"
                )
    else:
        ax.text2D(0.02, 0.02, "scenario file not loadable: obstacles not drawn", transform=ax.transAxes,
                  fontsize=8, color="tab:red")  # fmt: skip
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    what = "3-D paths" + (" and obstacles" if scenario is not None and scenario.obstacles else "")
    ax.set_title(_title(r, f"{what} (world frame, z stretched)"), fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)


def run_figures(r: RunTrace, scenario: Scenario | None, colours: dict[str, tuple[float, ...]],
                folder: Path, stem: str) -> list[tuple[Path, str]]:  # fmt: skip
    """The paper's figure set for one run: [(path, caption)]."""
    if r.trace is None or r.trace.empty:
        return []
    with_obstacles = " with the obstacles" if scenario is not None and scenario.obstacles else ""
    return [
        (run_xyz_figure(r, folder / f"{stem}_xyz.png"),
         f"{r.label} on {r.scenario}: desired and measured x, y, z and the error (paper figs 7-9, 17-19)"),
        (run_xy_figure(r, scenario, colours, folder / f"{stem}_xy.png"),
         f"{r.label} on {r.scenario}: X-Y paths of end-effector and platform (paper figs 10, 20, 25)"),
        (run_joints_figure(r, folder / f"{stem}_joints.png"),
         f"{r.label} on {r.scenario}: joint angles and platform heading (paper figs 11-14, 21-24)"),
        (run_3d_figure(r, scenario, folder / f"{stem}_3d.png"),
         f"{r.label} on {r.scenario}: 3-D view of the paths{with_obstacles} (paper figs 15-16, 26)"),
    ]  # fmt: skip
