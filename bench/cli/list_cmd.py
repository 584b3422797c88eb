"""`bench list`: the methods (each unavailable one with why), the shipped scenarios, the
families and the robots, one per line under a heading each."""

from __future__ import annotations

import argparse

from mmbench.bench.scenario.family import family_names, load_family
from mmbench.bench.scenario.model import load_scenario, scenario_names
from mmbench.methods.registry import METHODS, availability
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
  bench list | grep unavailable""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """`bench list` takes no option."""


def main(args: argparse.Namespace) -> int:
    print("methods:")
    for name, why in availability().items():
        note = "" if why is None else f"  [unavailable: {why}]"
        print(f"  {name:<16} {METHODS[name].description}{note}")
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


def robot_line(spec: RobotSpec) -> str:
    """`bench list`'s line for a robot: name, base type, DOF (base inputs + arm joints)."""
    nb, na = base_inputs(spec.base), len(spec.joints)
    dof = f"{nb + na:>2} DOF ({nb} base + {na} arm)"
    return f"{spec.name:<18} {spec.base:<10} {dof}  {spec.description}"
