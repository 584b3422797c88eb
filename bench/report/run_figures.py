"""The paper's figure set for one run: desired and measured x, y, z with the error; the
X-Y plot of end-effector and platform; the joint angles and the heading over time; a 3-D
view with the obstacle spheres (matplotlib, Agg, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mmbench.bench.report.figure_xy import _closest_centre, xy_panel
from mmbench.bench.report.styles import RunTrace, Style, save
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store import traces


def _need_trace(r: RunTrace) -> pd.DataFrame:
    if r.trace is None or r.trace.empty:
        raise ValueError(f"run {r.label} on {r.scenario} has no trace to plot")
    return r.trace


def _title(r: RunTrace, what: str) -> str:
    status = "" if r.status == "ok" else f" [{r.status}]"
    return f"{r.label} on {r.scenario}{status}: {what}"


TAIL_FRACTION = 0.2  # the tail window of the success rule: the last 20 % of the steps


def run_xyz_figure(r: RunTrace, path: Path) -> Path:
    """Desired and measured x, y, z over time, each beside its residual, and the error's
    norm on a log scale below (paper figs 7-9, 17-19).  Desired is a thick light line,
    measured a thin dark one on top: where they coincide the match is the point, and
    the residual panels show what the eye cannot."""
    tr = _need_trace(r)
    fig = Figure(figsize=(12, 10), layout="constrained")
    axes = fig.subplot_mosaic(
        [["x", "ex"], ["y", "ey"], ["z", "ez"], ["n", "n"]], height_ratios=[1, 1, 1, 1.1]
    )
    t = tr[traces.TIME].to_numpy()
    for i, a in enumerate("xyz"):
        ax = axes[a]
        ax.plot(t, tr[traces.REF[i]], color="#BBBBBB", lw=4.0, label=f"desired {a}_d")
        ax.plot(t, tr[traces.EE[i]], color="#332288", lw=1.1, label=f"measured {a}")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(fontsize=8, loc="best")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"desired and measured {a} (world frame)", fontsize=10)
        ex = axes[f"e{a}"]
        ex.plot(t, (tr[traces.EE[i]] - tr[traces.REF[i]]) * 1e3, color="#CC6677", lw=1.1)
        ex.axhline(0.0, color="0.5", lw=0.8)
        ex.set_ylabel(f"{a} - {a}_d [mm]")
        ex.grid(True, alpha=0.3)
        ex.set_title(f"residual in {a}", fontsize=10)
    n = axes["n"]
    e = tr[traces.ERROR].to_numpy(dtype=float) * 1e3
    n.plot(
        t[1:], np.where(e[1:] > 0, e[1:], np.nan), color="#117733", lw=1.2, label="|p_EE - p_ref|"
    )
    if len(t) > 2:
        n.axvspan(
            t[-1] - TAIL_FRACTION * (t[-1] - t[0]),
            t[-1],
            color="0.85",
            alpha=0.6,
            label=f"tail window (last {100 * TAIL_FRACTION:g} %)",
        )
    n.set_yscale("log")
    n.set_ylabel("error norm [mm] (log)")
    n.set_xlabel("time t [s]")
    n.grid(True, which="both", alpha=0.3)
    n.legend(fontsize=8, loc="upper right")
    n.set_title("residual norm", fontsize=10)
    for a in ("x", "y", "ex", "ey"):
        axes[a].sharex(axes["n"])
    fig.suptitle(
        _title(r, "desired vs measured end-effector position, with the residual"), fontsize=12
    )
    return save(fig, path)


def run_xy_figure(
    r: RunTrace, scenario: Scenario | None, colours: dict[str, tuple[float, ...]], path: Path
) -> Path:
    """X-Y plot of end-effector and platform (paper figs 10, 20, 25)."""
    fig = Figure(figsize=(6.5, 6), layout="constrained")
    ax = fig.subplots()
    st = {r.label: Style(colours.get(r.method, (0.5, 0.5, 0.5, 1.0)), "-", 1.5)}
    xy_panel(ax, [r], st, scenario, legend_methods=True)
    ax.set_title(_title(r, "X-Y paths of end-effector and platform"), fontsize=10)
    return save(fig, path)


def run_joints_figure(r: RunTrace, path: Path) -> Path:
    """Arm joint angles and platform heading over time (paper figs 11-14, 21-24)."""
    tr = _need_trace(r)
    phi = traces.BASE[2]
    cols = [*traces.joint_columns(tr), phi]
    n = len(cols)
    ncols = 2
    nrows = (n + 1) // ncols
    fig = Figure(figsize=(11, 2.6 * nrows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True)).ravel()
    for ax, c in zip(axes, cols, strict=False):
        name = "phi (platform heading)" if c == phi else c[len(traces.JOINT_PREFIX) :]
        ax.plot(tr[traces.TIME], tr[c], color="tab:blue", lw=1.2)
        ax.set_ylabel(f"{name} [rad]")
        ax.set_title(f"angular trajectory {name}", fontsize=10)
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[max(0, n - ncols) : n]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(_title(r, "joint angles and heading over time"), fontsize=12)
    return save(fig, path)


def run_3d_figure(r: RunTrace, scenario: Scenario | None, path: Path) -> Path:
    """3-D view: reference, end-effector and platform paths and the obstacle spheres
    (paper figs 15-16, 26)."""
    tr = _need_trace(r)
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot(*(tr[c] for c in traces.REF), color="k", ls=":", lw=1.5, label="reference")
    ax.plot(*(tr[c] for c in traces.EE), color="tab:blue", lw=1.5, label="end-effector")
    ax.plot(
        tr[traces.BASE[0]],
        tr[traces.BASE[1]],
        np.zeros(len(tr)),
        color="tab:orange",
        ls="--",
        lw=1.2,
        label="platform (on the ground)",
    )
    if scenario is not None:
        u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
        for i, o in enumerate(scenario.obstacles):
            cx, cy, cz = _closest_centre(o, [r])[0] if o.moving else o.center  # at closest approach
            for rad, kw in (
                (o.radius, {"color": "0.45", "alpha": 0.5}),
                (scenario.detection_radius(o), {"color": "0.6", "alpha": 0.12}),
            ):
                ax.plot_surface(
                    cx + rad * np.cos(u) * np.sin(v),
                    cy + rad * np.sin(u) * np.sin(v),
                    cz + rad * np.cos(v),
                    linewidth=0,
                    **kw,
                )
            if i == 0:
                ax.plot(
                    [], [], color="0.45", lw=6, alpha=0.5, label="obstacle $R_o$ (and $R_d$, faint)"
                )
    else:
        ax.text2D(
            0.02,
            0.02,
            "no recorded scenario: obstacles not drawn",
            transform=ax.transAxes,
            fontsize=8,
            color="tab:red",
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    what = "3-D paths" + (" and obstacles" if scenario is not None and scenario.obstacles else "")
    ax.set_title(_title(r, f"{what} (world frame, z stretched)"), fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    return save(fig, path)


def run_figures(
    r: RunTrace,
    scenario: Scenario | None,
    colours: dict[str, tuple[float, ...]],
    folder: Path,
    stem: str,
) -> list[tuple[Path, str]]:
    """The paper's figure set for one run: [(path, caption)]."""
    if r.trace is None or r.trace.empty:
        return []
    with_obstacles = " with the obstacles" if scenario is not None and scenario.obstacles else ""
    return [
        (
            run_xyz_figure(r, folder / f"{stem}_xyz.png"),
            f"{r.label} on {r.scenario}: desired and measured x, y, z, their residuals and the error norm (paper figs 7-9, 17-19)",
        ),
        (
            run_xy_figure(r, scenario, colours, folder / f"{stem}_xy.png"),
            f"{r.label} on {r.scenario}: X-Y paths of end-effector and platform (paper figs 10, 20, 25)",
        ),
        (
            run_joints_figure(r, folder / f"{stem}_joints.png"),
            f"{r.label} on {r.scenario}: joint angles and platform heading (paper figs 11-14, 21-24)",
        ),
        (
            run_3d_figure(r, scenario, folder / f"{stem}_3d.png"),
            f"{r.label} on {r.scenario}: 3-D view of the paths{with_obstacles} (paper figs 15-16, 26)",
        ),
    ]
