"""`bench new method NAME [--dir DIR]`: write a pip-installable package for a new method
(`bench.tools.new_method`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mmbench.bench.tools.new_method import fields, write_package

NAME = "new"
SUMMARY = "write a pip-installable package for a new method"
HELP = (
    "Write a package holding a new method: a pyproject with the `mmbench.methods` entry "
    "point, the method module (a damped least-squares tracker to edit, with its "
    "Settings), a test that runs `bench check NAME` and a README.  `pip install -e DIR` "
    "makes it a method of `bench list`, `bench run` and `bench report`; docs/your_method.md "
    "walks through it.",
    """examples:
  bench new method my_ctrl --dir my-ctrl   # then: pip install -e my-ctrl
  bench new method my_ctrl                 # into ./mmbench-my-ctrl""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=["method"], help="what to write: a method package")
    p.add_argument("name", help="the method's name, [a-z][a-z0-9_]*: also its package's")
    p.add_argument(
        "--dir", type=Path, default=None, help="the folder to write (default: ./mmbench-NAME)"
    )


def main(args: argparse.Namespace) -> int:
    folder = args.dir if args.dir is not None else Path(fields(args.name)["dist"])
    for path in write_package(args.name, folder):
        print(path)
    print(f"next: pip install -e {folder} && bench check {args.name}")
    return 0
