"""`bench run`: its options, and the call of the suite with them; the summary it prints
when done is `summary`'s."""

from __future__ import annotations

import argparse
from pathlib import Path

from mmbench.bench.cli.options import max_steps_type, parse_sets
from mmbench.bench.cli.summary import outcome_text
from mmbench.bench.limits import MAX_JOBS, MAX_SEED, MAX_SEEDS, MAX_STEPS
from mmbench.bench.run.executors import EXECUTORS, TRACE_POLICIES
from mmbench.bench.run.grid import parse_grid
from mmbench.bench.run.single import DEFAULT_TIMEOUT_S
from mmbench.bench.run.suite import run_suite
from mmbench.bench.scenario.select import seed_type
from mmbench.bench.store.folder import out_folder

NAME = "run"
SUMMARY = "run methods on scenarios, write runs.csv"
DEFAULT_OUT = Path("results")
MAX_TIMEOUT_S = 1e6  # `--timeout`: 11.6 days; a longer limit is no limit

HELP = (
    "Run methods on scenarios: one run per (method, scenario, seed), each a row in "
    "OUT/runs.csv (merged with the rows already there; a row with the same key is "
    "replaced) and a trace beside it, then print a summary table.  A method that fails "
    "or diverges, or a run past --timeout, is a row with its status, never a crash; "
    "Ctrl-C stops the command (exit 130) and leaves no row for the run it cut.",
    """NAMES is a name, a comma-separated list or `all` (see `bench list`); a scenario
may also be a path to a .toml file.  A family (`bench list`'s families:, or a
family file) is expanded once per seed: --seed 0-99 runs its instances 0..99,
rows with scenario = FAMILY and seed = k (`bench scenario FAMILY --seed k`
prints one); `all` is the shipped scenarios, without the families.

--set scoping (the settings used are recorded in each row's `settings` column):
  --set KEY=VALUE         applies to every selected method; KEY must be a
                          setting of each of them, else a usage error lists
                          the valid keys
  --set METHOD.KEY=VALUE  applies to METHOD only, which must be selected; it
                          wins over an unscoped --set KEY=VALUE, whatever
                          their order
  --grid [METHOD.]KEY=V1,V2,...
                          runs every combination of the grid's values (the
                          first --grid varies slowest), each its own rows;
                          scoped as --set; a key given by --set and --grid
                          at the same scope is a usage error

success (the summary's `success`; why not: the row's `success_reason`):
  status ok, tail error <= 10 mm (over the steps of the last 20 % whose
  reference is clear of every detection sphere R_o + R_E from settle_s = 1 s
  before to 1 s after: a safe detour is no tracking error; none: not judged),
  final error
  <= 10 mm, and with obstacles a clearance never below R_E - 1 mm (inside R_E
  the hand touches the obstacle); the RMS error (<= 10 mm) counts only without
  obstacles or where the scenario's [success] table sets rms_error_m.  Being
  real time (`real_time`: step time p99.9 and CPU max within dt) is shown
  beside it, since it depends on the machine.

limits (each a one-line error, exit 2, before any run; bench/limits.py):
  a scenario file is a regular file of at most 1 MiB; name [a-z0-9_]{1,64};
  duration (0, 3600] s, dt [1e-4, 1] s, at most --max-steps steps (default
  200000); coordinates within +-1000 m, radii (0, 100] m, at most 100
  obstacles; --seed: at most 10000 seeds, each in [0, 2**32 - 1].

examples:
  bench run --method all --scenario all --out /tmp/results
  bench run --method pinv_nullspace,qp_ik --scenario line_noisy --seed 0-4 \\
      --set kp=10 --set qp_ik.solver=daqp
  bench run --method qp_ik --scenario obstacle_field --seed 0-9 \\
      --grid kp=5,10,20 --grid solver=osqp,daqp""",
)


def add_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument(
        "--method",
        "--methods",
        dest="method",
        required=True,
        metavar="NAMES",
        help="NAME, NAME,NAME,... or all",
    )
    r.add_argument(
        "--scenario",
        required=True,
        metavar="NAMES",
        help="NAME, NAME,NAME,..., all, or a path to a .toml file",
    )
    r.add_argument(
        "--robot",
        default=None,
        metavar="NAME|PATH.toml",
        help="run on this robot (a name from `bench list`, or a robot file) "
        "instead of the scenario's",
    )
    r.add_argument(
        "--seed",
        type=seed_type,
        default=(0,),
        metavar="SEEDS",
        help=f"N, N,M,... or A-B; one run per seed (default 0); each in "
        f"[0, {MAX_SEED}], at most {MAX_SEEDS}",
    )
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="[METHOD.]KEY=VALUE",
        help="override a method setting (repeatable); scoping: see below",
    )
    r.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="[METHOD.]KEY=V1,V2,...",
        help="run every combination of these setting values (repeatable)",
    )
    r.add_argument(
        "--out", type=out_folder, default=str(DEFAULT_OUT), help="results folder (default results/)"
    )
    r.add_argument(
        "--resume",
        action="store_true",
        help="skip runs whose row already exists in runs.csv (a row whose "
        "scenario file has changed since is rerun, with a note)",
    )
    r.add_argument("--keep-changed", action="store_true", help="with --resume: skip those rows too")
    r.add_argument(
        "--max-steps",
        type=max_steps_type,
        default=MAX_STEPS,
        metavar="N",
        help=f"most steps (duration / dt) a scenario may have (default {MAX_STEPS})",
    )
    r.add_argument(
        "--timeout",
        type=timeout_type,
        default=DEFAULT_TIMEOUT_S,
        metavar="SECONDS",
        help=f"wall time a run may take (setup and steps) before it ends as status "
        f"timeout, its row kept, the others going on (default "
        f"{DEFAULT_TIMEOUT_S:g}, at most {MAX_TIMEOUT_S:.0f})",
    )
    _add_parallel_arguments(r)


def _add_parallel_arguments(r: argparse.ArgumentParser) -> None:
    """`bench run`'s executor options (docs/campaigns.md)."""
    r.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help=f"runs at once (docs/campaigns.md): local worker processes, or the "
        f"LocalCluster's Dask workers (default 1: serial; at most {MAX_JOBS}); "
        "each row records it (`jobs`): step times under parallel load differ",
    )
    r.add_argument(
        "--isolate",
        action="store_true",
        help="make even --jobs 1's runs in a watched worker process: a run that crashes "
        "it (segfault, abort, out of memory) is a `crashed` row, one stuck in native "
        "code past --timeout a `timeout` row, and the others go on (--jobs N always does)",
    )
    r.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local (this machine) or dask (a dask.distributed cluster: pip "
        "install 'mmbench[dask]')",
    )
    r.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="with --executor dask: the scheduler (default $DASK_SCHEDULER_ADDRESS, "
        "else a LocalCluster of --jobs workers)",
    )
    r.add_argument(
        "--traces",
        choices=TRACE_POLICIES,
        default="all",
        help="per-step traces kept: all runs, only those not a success, every "
        "run's step times only (timing: ~5 KB a run, for big campaigns), or "
        "none (default all)",
    )
    r.add_argument(
        "--store",
        choices=("csv", "parquet"),
        default=None,
        help="where the rows and traces go: csv (runs.csv and a file a trace) or parquet "
        "(runs.parquet/ and traces.parquet/, a few part files for any number of runs: "
        "for campaigns past ~10^4 runs and cluster filesystems; pip install "
        "'mmbench[parquet]'); default: the --out folder's own, else csv "
        "(docs/campaigns.md#the-columnar-store)",
    )


def timeout_type(text: str) -> float:
    """`--timeout SECONDS`: a number in (0, MAX_TIMEOUT_S]."""
    try:
        seconds = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not 0 < seconds <= MAX_TIMEOUT_S:  # NaN fails it too
        raise argparse.ArgumentTypeError(f"{text!r}: need seconds in (0, {MAX_TIMEOUT_S:.0f}]")
    return seconds


def main(args: argparse.Namespace) -> int:
    df = run_suite(
        methods=args.method,
        scenarios=args.scenario,
        robot=args.robot,
        seeds=args.seed,
        overrides=parse_sets(args.set),
        grid=parse_grid(args.grid),
        out_dir=Path(args.out),
        rerun=not args.resume,
        keep_changed=args.keep_changed,
        max_steps=args.max_steps,
        timeout_s=args.timeout,
        jobs=args.jobs,
        executor=args.executor,
        scheduler=args.scheduler,
        traces=args.traces,
        isolate=args.isolate,
        store=args.store,
    )
    print(outcome_text(df, Path(args.out), skipped=df.attrs["skipped"]))
    return 0
