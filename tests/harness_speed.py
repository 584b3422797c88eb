"""How fast the harness is around the methods (not a test: it prints numbers).

    python -m tests.harness_speed [--runs 30] [--method qp_ik] [--scenario line_noisy]
    python -m tests.harness_speed --merge-only
    python -m tests.harness_speed --per-step [--repeats 5]

1. Per-run harness overhead: `bench run` (a subprocess, as a user runs it) of `runs`
   and of 5 seeds; (T_runs - T_5) / (runs - 5) is the wall time a run adds, start-up
   and imports cancelled out; minus the mean time the method's steps took (from the
   traces) it is the harness's own time per run.  `--pythonpath DIR` measures another
   checkout (DIR/mmbench/{bench,methods,robots}: e.g. links to a `git archive` of it).
3. Per step (`--per-step`): in this process, a method with no work of its own (it
   returns the commands of a pinv_nullspace run, in order) runs the paper robot's `line` and `obstacle` and TIAGo's
   `tiago_line`; the loop's wall time (`run.single._steps`, timed around the call)
   minus the steps' own wall times (the trace's step_time_us), divided by the steps, is
   the harness's own time a step: plant, record, checks, observation.  Beside it, in
   the same process and interleaved with the runs, the kinematic floor (forward
   kinematics plus the frame Jacobian, `perf.floor_step`) timed per call; the ratio of
   the two medians is the one to compare across machines.
2. Merge: the time to save one new row into a runs.csv that holds 1 000 and 10 000
   rows, by a full read-merge-write (what every save did before) and by the append
   `runs_file.save_runs` makes now.
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.store import load_runs, runs_append, save_runs
from mmbench.bench.store.runs_file import RUNS_FILE, run_id
from mmbench.bench.store.traces import read_trace_file
from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

PYTHONPATH: str | None = None  # --pythonpath: the checkout `bench run` is measured in


def _bench_run(out: Path, method: str, scenario: str, seeds: int) -> float:
    cmd = [
        sys.executable,
        "-m",
        "mmbench.bench",
        "run",
        "--method",
        method,
        "--scenario",
        scenario,
        "--seed",
        f"0-{seeds - 1}",
        "--out",
        str(out),
    ]
    t0 = time.perf_counter()
    env = os.environ.copy()
    if PYTHONPATH:
        env["PYTHONPATH"] = PYTHONPATH
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def _method_time_s(out: Path) -> float:
    runs = load_runs(out)
    total = [np.nansum(read_trace_file(out / t)["step_time_us"]) / 1e6 for t in runs["trace"]]
    return float(np.mean(total))


def overhead(method: str, scenario: str, runs: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        small, big = Path(tmp) / "small", Path(tmp) / "big"
        t_small = _bench_run(small, method, scenario, 5)
        t_big = _bench_run(big, method, scenario, runs)
        per_run = (t_big - t_small) / (runs - 5)
        steps = _method_time_s(big)
    print(
        f"bench run --method {method} --scenario {scenario}: {runs} runs {t_big:.2f} s, "
        f"5 runs {t_small:.2f} s"
    )
    print(
        f"  per run {per_run * 1e3:.1f} ms, of it the method's steps {steps * 1e3:.1f} ms: "
        f"harness overhead {(per_run - steps) * 1e3:.1f} ms a run"
    )


def _table(row: pd.Series, n: int) -> pd.DataFrame:
    df = pd.DataFrame([row] * n).reset_index(drop=True)
    df["seed"] = np.arange(n, dtype=np.int64) + 1_000_000
    df["run_id"] = [
        run_id(r.method, r.settings, r.scenario, r.robot, r.seed) for r in df.itertuples()
    ]
    return df


def merge(sizes: tuple[int, ...] = (1_000, 10_000), saves: int = 10) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        seed_dir = Path(tmp) / "one"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "mmbench.bench",
                "run",
                "--method",
                "pinv_nullspace",
                "--scenario",
                "line",
                "--out",
                str(seed_dir),
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        row = load_runs(seed_dir).iloc[0]
        for n in sizes:
            for how in ("full read-merge-write", "append"):
                folder = Path(tmp) / f"{n}_{how[0]}"
                save_runs(folder, _table(row, n))  # n rows, written in full
                new = _table(row, n + saves).iloc[n:]
                t0 = time.perf_counter()
                for i in range(saves):
                    if how != "append":
                        runs_append.forget(folder / RUNS_FILE)
                    save_runs(folder, new.iloc[[i]])
                ms = (time.perf_counter() - t0) / saves * 1e3
                assert len(load_runs(folder)) == n + saves
                print(f"merge one row into {n:>6} rows, {how:>22}: {ms:8.1f} ms")


class Replay(Method):
    """A method with no work of its own: the commands of a recorded run, in order
    (`COMMANDS`, set before the run), so the run follows that run's path."""

    COMMANDS: list[Command] = []

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        self.commands = Replay.COMMANDS

    def step(self, obs: Observation) -> Command:
        return self.commands[obs.k]


def _floor_us(robot_name: str, calls: int = 2000) -> float:
    """Median wall time [us] of one floor call (forward kinematics + frame Jacobian)."""
    from mmbench.bench.run.perf import floor_step
    from mmbench.bench.scenario.model import initial_state, load_scenario
    from mmbench.robots.model import load_robot

    robot = load_robot(robot_name)
    sc = load_scenario("tiago_line" if robot_name == "tiago" else "line")
    obs = Observation(0, 0.0, initial_state(sc, robot))
    step = floor_step(robot)
    t = np.empty(calls)
    for i in range(calls):
        a = time.perf_counter_ns()
        step(obs)
        t[i] = time.perf_counter_ns() - a
    return float(np.median(t)) / 1e3


def per_step(repeats: int) -> None:
    """The harness's own time a step, and the floor, in this process (module docstring); the path is pinv_nullspace's."""
    from mmbench.bench.run import single
    from mmbench.bench.scenario.model import load_scenario

    cases = [("paper_mm", "line"), ("paper_mm", "obstacle"), ("tiago", "tiago_line")]
    loop_ns: list[int] = []
    real_steps = single._steps

    def timed(*args: object, **kwargs: object) -> object:
        a = time.perf_counter_ns()
        end = real_steps(*args, **kwargs)  # type: ignore[arg-type]
        loop_ns.append(time.perf_counter_ns() - a)
        return end

    single._steps = timed  # type: ignore[assignment]
    try:
        print(
            "| robot | scenario | steps | harness a step, median of runs [us] | max of runs [us] | floor [us] | harness / floor |"
        )
        print("|---|---|--:|--:|--:|--:|--:|")
        for robot, name in cases:
            sc = load_scenario(name)
            per, floors = [], []
            recorded = single.run("pinv_nullspace", sc).trace
            u = recorded[[c for c in recorded.columns if c.startswith("u_")]].to_numpy()[1:]
            # the class the run resolves by name (this file may be __main__ too)
            importlib.import_module("tests.harness_speed").Replay.COMMANDS = [
                Command(row.copy()) for row in u
            ]
            single.run("tests.harness_speed:Replay", sc)  # warm: imports, caches
            for _ in range(repeats):
                loop_ns.clear()
                res = single.run("tests.harness_speed:Replay", sc)
                steps = int(res.row["steps"])
                own = np.nansum(res.trace["step_time_us"].to_numpy()) * 1e3
                per.append((loop_ns[0] - own) / steps / 1e3)
                floors.append(_floor_us(robot))
            med, floor = float(np.median(per)), float(np.median(floors))
            print(
                f"| {robot} | {name} | {steps} | {med:.1f} | {max(per):.1f} | {floor:.2f} | "
                f"{med / floor:.1f} |"
            )
    finally:
        single._steps = real_steps  # type: ignore[assignment]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=30)
    p.add_argument("--method", default="qp_ik")
    p.add_argument("--scenario", default="line_noisy")
    p.add_argument("--merge-only", action="store_true")
    p.add_argument("--overhead-only", action="store_true")
    p.add_argument("--pythonpath", default=None)
    p.add_argument("--per-step", action="store_true")
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args(argv)
    if a.per_step:
        per_step(a.repeats)
        return
    global PYTHONPATH
    PYTHONPATH = a.pythonpath
    if not a.merge_only:
        overhead(a.method, a.scenario, a.runs)
    if not a.overhead_only:
        merge()


if __name__ == "__main__":
    main()
