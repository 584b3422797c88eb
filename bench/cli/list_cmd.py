"""`bench list`: the methods (the shipped ones and those installed distributions register
as entry points, each unavailable one with why), the shipped scenarios, the families and
the robots, one per line under a heading each."""

from __future__ import annotations

import argparse

from mmbench.bench.run.suite import resolve_methods
from mmbench.bench.scenario.family import family_names, load_family
from mmbench.bench.scenario.model import load_scenario, scenario_names
from mmbench.methods.base import settings_dict
from mmbench.methods.registry import (
    availability,
    description,
    get_entry,
    make_settings,
    method_origin,
)
from mmbench.robots import ROBOTS, RobotSpec
from mmbench.robots.spec import base_inputs

NAME = "list"
SUMMARY = "methods, scenarios, families and robots"
HELP = (
    "List the methods (each unavailable one with the reason and its install hint), the "
    "shipped scenarios, the scenario families and the robots, one per line under a "
    "heading each.",
    """examples:
  bench list
  bench list --method qp_ik,my_pkg.ctrl:MyController""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--method",
        "--methods",
        dest="methods",
        default=None,
        metavar="NAMES",
        help="only these methods (names, package.module:Class or file.py:Class), each with "
        "where it comes from and its settings' defaults",
    )


def main(args: argparse.Namespace) -> int:
    if args.methods is not None:
        for name in resolve_methods(args.methods):
            print(method_block(name))
        return 0
    print("methods:")
    for name, why in availability().items():
        if why is not None:
            note = f"  [unavailable: {why}]"
        elif get_entry(name).outside:
            note = f"  [{method_origin(name).text()}]"
        else:
            note = ""
        print(f"  {name:<16} {description(name)}{note}")
    print("scenarios:")
    for name in scenario_names():
        print(f"  {name:<18} {load_scenario(name).description}")
    print("families:")
    for name in family_names():
        print(f"  {name:<18} {load_family(name).description}")
    print("robots:")
    for name in sorted(ROBOTS):
        print(f"  {robot_line(ROBOTS[name])}")
    return 0


def method_block(name: str) -> str:
    """`bench list --method NAME`: its line, its origin and its settings' defaults."""
    origin = method_origin(name)
    settings = settings_dict(make_settings(name))
    lines = [f"{name}: {description(name)}", f"  origin: {origin.text()}", "  settings:"]
    lines += [f"    {k} = {v!r}" for k, v in sorted(settings.items())] or ["    (none)"]
    return "\n".join(lines)


def robot_line(spec: RobotSpec) -> str:
    """`bench list`'s line for a robot: name, base type, DOF (base inputs + arm joints)."""
    nb, na = base_inputs(spec.base), len(spec.joints)
    dof = f"{nb + na:>2} DOF ({nb} base + {na} arm)"
    return f"{spec.name:<18} {spec.base:<10} {dof}  {spec.description}"
