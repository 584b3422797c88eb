"""A run's record: the runner's per-row arrays, filled step by step, and the trace they
become (`traces/<run_id>.npz`'s columns, named in `store.traces`; its tracking error and
clearance computed by `metrics`).  Row 0 is the start (t = 0): no command."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import numpy.typing as npt
import pandas as pd

from mmbench.bench.run.metrics import obstacle_distances, tracking_error
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store import traces
from mmbench.robots.model import Robot


class Record:
    """The run's arrays: states S, end-effector P, commands U, applied commands UA,
    saturation flags SAT, step wall times T_NS and CPU times C_NS [ns] and the method's
    info dicts, one row per step made (`done` of them) after the start."""

    def __init__(self, n: int, robot: Robot, s0: np.ndarray) -> None:
        nu, ns = robot.nu, robot.n_state
        # one preallocated array, a row a step: [s, p, u, u applied] (`add` writes a row
        # in one assignment); S, P, U and UA are its column blocks
        self.X = np.full((n + 1, ns + 3 + 2 * nu), np.nan)
        self.S = self.X[:, :ns]
        self.P = self.X[:, ns : ns + 3]
        self.U = self.X[:, ns + 3 : ns + 3 + nu]
        self.UA = self.X[:, ns + 3 + nu :]
        self.SAT = np.zeros(n + 1, dtype=bool)
        self.T_NS = np.zeros(n + 1, dtype=np.int64)
        self.C_NS = np.zeros(n + 1, dtype=np.int64)
        self.infos: list[dict[str, float]] = [{}]
        self.S[0], self.P[0] = s0, robot.ee_position(s0)
        self.done = 0
        self._reference: np.ndarray | None = None

    def reference(self, sc: Scenario) -> np.ndarray:
        """p_ref at every row's time k dt [m], shape (n + 1, 3), computed once: the
        runner's divergence check and the trace read the same values."""
        if self._reference is None:
            t = np.arange(len(self.SAT)) * sc.dt
            self._reference = sc.reference.position(t)
        return self._reference

    def add(self, row: list[float], saturated: bool, info: dict[str, float]) -> None:
        """Step `done` made: its row [s, p, u, u applied] (floats) and whether the plant
        saturated it (its times already in T_NS[done + 1] and C_NS[done + 1])."""
        i = self.done + 1
        self.X[i] = row
        self.SAT[i] = saturated
        self.infos.append(info)
        self.done = i

    def trace(self, robot: Robot, sc: Scenario) -> pd.DataFrame:
        """The trace of the rows made so far."""
        m = self.done + 1
        S, P, U, UA, T_NS = self.S[:m], self.P[:m], self.U[:m], self.UA[:m], self.T_NS[:m]
        k = np.arange(m)
        t = cast(npt.NDArray[np.float64], k * sc.dt)  # int * float: float64
        R = self.reference(sc)[:m]
        cols: dict[str, Any] = {traces.STEP: k, traces.TIME: t}
        for i, name in enumerate(traces.REF):
            cols[name] = R[:, i]
        for i, name in enumerate(traces.EE):
            cols[name] = P[:, i]
        cols[traces.ERROR] = tracking_error(P, R)
        for i, name in enumerate(traces.BASE):
            cols[name] = S[:, i]
        for i, j in enumerate(robot.joint_names):
            cols[f"{traces.JOINT_PREFIX}{j}"] = S[:, 3 + i]
        u_names = robot.input_names  # diff drive: v, omega, joints; holonomic: vx, vy, omega
        for i, j in enumerate(u_names):
            cols[f"u_{j}"] = U[:, i]
        for i, j in enumerate(u_names):
            cols[f"applied_{j}"] = UA[:, i]
        cols[traces.SATURATED] = self.SAT[:m]
        cols[traces.STEP_TIME] = np.where(k > 0, T_NS / 1e3, np.nan)
        cols[traces.STEP_CPU] = np.where(k > 0, self.C_NS[:m] / 1e3, np.nan)
        trace = pd.DataFrame(cols)
        infos = self.infos[:m]
        for key in sorted({key for info in infos for key in info}):
            trace[traces.info_column(key)] = [info.get(key, np.nan) for info in infos]
        trace[traces.OBSTACLE_DISTANCE] = obstacle_distances(
            trace[list(traces.EE)].to_numpy(), sc, t
        )
        return trace
