"""`bench scenario FAMILY --seed K`: print a family's instance K as a scenario file.

The text printed is the instance exactly (its sha256 is the rows' `scenario_sha256`), so
`bench run --scenario FILE --seed K` on the saved text makes the rows the family makes
with seed K; its first line, a comment, names the family and the seed.
"""

from __future__ import annotations

import argparse
import sys

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_SEED
from mmbench.bench.scenario.expand import instance_of
from mmbench.bench.scenario.family import family_names, load_family
from mmbench.bench.scenario.model import scenario_names
from mmbench.bench.scenario.select import seed_type

NAME = "scenario"
SUMMARY = "print a family's instance as a scenario file"
HELP = (
    "Print instance K of a scenario family (a name from `bench list`'s families, or a "
    "family .toml file) as a scenario file: the same text for the same family and seed "
    "on every machine.  `bench run --scenario FAMILY --seed K` runs exactly this "
    "instance, and so does `bench run --scenario FILE --seed K` on the saved text.",
    """examples:
  bench scenario obstacle_field --seed 3
  bench scenario tiago_lines --seed 0 > /tmp/tiago_lines_0.toml""",
)


def one_seed(text: str) -> int:
    """`--seed K`: one seed in [0, MAX_SEED]."""
    seeds = seed_type(text)
    if len(seeds) != 1:
        raise UsageError(f"scenario: --seed {text[:40]!r}: one seed, an integer in [0, {MAX_SEED}]")
    return seeds[0]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("family", metavar="FAMILY", help="a family name or a family .toml file")
    p.add_argument(
        "--seed",
        type=one_seed,
        default=0,
        metavar="K",
        help=f"which instance, in [0, {MAX_SEED}] (default 0)",
    )


def main(args: argparse.Namespace) -> int:
    name = args.family
    if name in scenario_names() and name not in family_names():
        raise UsageError(
            f"scenario: {name!r} is a scenario, not a family: its file is "
            f"bench/scenario/scenarios/{name}.toml (families: {', '.join(family_names())})"
        )
    sys.stdout.write(instance_of(load_family(name), args.seed).text)
    return 0
