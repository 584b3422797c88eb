"""The `bench` command: list, run (and the subcommands other modules register).

A user's mistake (unknown name, bad option, invalid scenario file) prints one line to
stderr naming the bad value and the valid choices, and exits 2, with no traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from mmbench.bench.errors import USER_ERRORS, UsageError

DEFAULT_OUT = Path("results")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's own usage errors: one line too
        raise UsageError(f"{self.prog}: {message}")


def split_names(value: str, universe: Sequence[str], kind: str) -> list[str]:
    """NAMES: a name, a comma-separated list or `all` (all of `universe`)."""
    if value.strip() == "all":
        return list(universe)
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise UsageError(f"empty {kind} list {value!r}")
    return names


def seed_type(value: str) -> tuple[int, ...]:
    """SEEDS: N, a comma-separated list N,M,... or a range A-B (inclusive)."""
    allowed = "must be a non-negative integer N, a list N,M,... or a range A-B"
    seeds: list[int] = []
    for part in value.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise UsageError(f"--seed {value!r}: {allowed}") from None
        if a < 0 or b < a:
            raise UsageError(f"--seed {value!r}: {allowed}")
        seeds.extend(range(a, b + 1))
    return tuple(dict.fromkeys(seeds))


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = val.strip()
    return out


def cmd_list(args: argparse.Namespace) -> int:
    from mmbench.bench.scenario import load_scenario, scenario_names
    from mmbench.methods.registry import METHODS, availability
    from mmbench.robots import ROBOTS

    print("methods:")
    for name, why in availability().items():
        note = "" if why is None else f"  [unavailable: {why}]"
        print(f"  {name:<16} {METHODS[name].description}{note}")
    print("scenarios:")
    for name in scenario_names():
        print(f"  {name:<18} {load_scenario(name).description}")
    print("robots:")
    for name in sorted(ROBOTS):
        print(f"  {name:<10} {ROBOTS[name].description}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from mmbench.bench.suite import run_suite

    run_suite(
        methods=args.method,
        scenarios=args.scenario,
        robot=args.robot,
        seeds=args.seed,
        overrides=parse_sets(args.set),
        out_dir=Path(args.out),
        rerun=not args.resume,
    )
    return 0


# subcommands that live in their own modules register here: name -> (add_arguments, run)
EXTRA_COMMANDS: dict[str, tuple[str, str]] = {
    "perf": ("mmbench.bench.perf", "time every method's step in one process, interleaved"),
    "report": ("mmbench.bench.report", "comparison report (Markdown, HTML, PNG) from runs.csv"),
}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="bench", description="mmbench: benchmark motion control of mobile manipulators"
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="methods, scenarios and robots").set_defaults(func=cmd_list)

    r = sub.add_parser("run", help="run methods on scenarios, write runs.csv")
    r.add_argument("--method", required=True, help="NAME, NAME,NAME or all")
    r.add_argument("--scenario", required=True, help="NAME, NAME,NAME, all, or a path to a .toml")
    r.add_argument("--robot", default=None, help="run on this robot instead of the scenario's")
    r.add_argument("--seed", type=seed_type, default=(0,),
                   help="SEEDS: N, N,M,... or A-B; one run per seed (default 0)")  # fmt: skip
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a method setting (repeatable)")  # fmt: skip
    r.add_argument("--out", default=str(DEFAULT_OUT), help="results folder (default results/)")
    r.add_argument("--resume", action="store_true",
                   help="skip runs whose row already exists in runs.csv")  # fmt: skip
    r.set_defaults(func=cmd_run)

    import importlib

    for name, (module, help_text) in EXTRA_COMMANDS.items():
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        sp = sub.add_parser(name, help=help_text)
        mod.add_arguments(sp)
        sp.set_defaults(func=mod.main)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except USER_ERRORS as exc:
        print(f"bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
