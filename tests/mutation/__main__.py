"""`python -m tests.mutation [NAME ...] [--list] [--jobs N]`: the mutation check.

Runs the selected tests once on an unmutated copy (a catch means something only if they
pass there), then applies each mutation in its own scratch copy and runs its tests.
Prints a Markdown table and the kill rate on stdout; exits 1 if a mutation survives
(unless it is marked `equivalent`), is stale, or its tests cannot run, or if the tests
fail on the unmutated source.  Progress goes to stderr when stderr is a terminal.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

from tests.mutation.engine import (
    BROKEN,
    CAUGHT,
    STALE,
    SURVIVED,
    Mutation,
    Outcome,
    StaleMutation,
    check_source,
    run_clean,
    run_one,
)
from tests.mutation.mutations import MUTATIONS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m tests.mutation",
        description="Apply each mutation to a scratch copy of the source, run the tests "
        "that should catch it, and report the kill rate.",
        epilog="examples:\n  python -m tests.mutation\n  python -m tests.mutation --list\n"
        "  python -m tests.mutation plant_ qp_obstacle_row_sign",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="run only the mutations whose name contains one of these",
    )
    p.add_argument("--list", action="store_true", help="print the mutations and exit")
    p.add_argument("--jobs", type=int, default=2, help="mutants run in parallel (default 2)")
    p.add_argument(
        "--no-clean",
        action="store_true",
        help="skip the run of the selected tests on the unmutated source",
    )
    return p


def select(names: list[str]) -> tuple[Mutation, ...]:
    if not names:
        return MUTATIONS
    return tuple(m for m in MUTATIONS if any(n in m.name for n in names))


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _short(test: str) -> str:
    """A node id without its directory, to keep the table readable."""
    return test.removeprefix("tests/")


def table(outcomes: list[Outcome]) -> str:
    lines = [
        "| mutation | what | file | caught | failing tests | s |",
        "|---|---|---|---|---|---|",
    ]
    for o in outcomes:
        m = o.mutation
        caught = {CAUGHT: "yes", SURVIVED: "no", STALE: "STALE", BROKEN: "BROKEN"}[o.status]
        if o.status == SURVIVED and m.equivalent:
            caught = f"no (equivalent: {m.equivalent})"
        tests = ", ".join(_short(t) for t in o.failed_tests) or (o.detail.splitlines() or [""])[0]
        lines.append(
            f"| {m.name} | {_cell(m.what)} | {m.path} | {_cell(caught)} | "
            f"{_cell(tests)} | {o.seconds:.1f} |"
        )
    return "\n".join(lines)


def _all_tests(mutations: tuple[Mutation, ...]) -> tuple[str, ...]:
    """The union of the selections: node ids deduplicated, each -k expression once."""
    out: list[str] = []
    for m in mutations:
        out += [t for t in m.tests if t not in out and not t.startswith("-k ")]
    keys = sorted({t for m in mutations for t in m.tests if t.startswith("-k ")})
    if keys:  # one -k per call: or them
        out.append("-k " + " or ".join(f"({k[3:]})" for k in keys))
    return tuple(out)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    mutations = select(args.names)
    if not mutations:
        print(f"no mutation matches {' '.join(args.names)}", file=sys.stderr)
        return 2
    if args.list:
        for m in mutations:
            print(f"{m.name}\t{m.path}\t{m.what}")
        return 0
    tty = sys.stderr.isatty()
    start = time.perf_counter()
    stale = []
    for m in mutations:  # before spending minutes on the rest
        try:
            check_source(m)
        except StaleMutation as exc:
            stale.append(str(exc))
    outcomes: list[Outcome] = []
    clean_failed: tuple[str, ...] = ()
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        clean = None if args.no_clean else pool.submit(run_clean, _all_tests(mutations))
        futures = {pool.submit(run_one, m): m for m in mutations}
        for done, fut in enumerate(as_completed(futures), 1):
            o = fut.result()
            outcomes.append(o)
            if tty:
                print(
                    f"[{done}/{len(futures)}] {o.mutation.name}: {o.status} ({o.seconds:.0f} s)",
                    file=sys.stderr,
                )
        if clean is not None:
            res = clean.result()
            clean_failed = res.failed
            if res.code not in (0,) and not clean_failed:
                clean_failed = (f"pytest exit {res.code}",)
    order = {m.name: i for i, m in enumerate(mutations)}
    outcomes.sort(key=lambda o: order[o.mutation.name])

    caught = sum(o.caught for o in outcomes)
    print("## Mutation check\n")
    print(table(outcomes))
    print(
        f"\nKill rate: {caught}/{len(outcomes)} = {100.0 * caught / len(outcomes):.1f} %"
        f" ({time.perf_counter() - start:.0f} s)"
    )
    equivalent = [o for o in outcomes if o.status == SURVIVED and o.mutation.equivalent]
    if equivalent:
        print(f"Equivalent (allowed to survive): {', '.join(o.mutation.name for o in equivalent)}")
    bad = [o for o in outcomes if not o.acceptable]
    for o in bad:
        if o.detail:
            print(f"\n{o.mutation.name} ({o.status}):\n```\n{o.detail}\n```")
    if clean_failed:
        print(
            "\nThese tests fail on the unmutated source, so their catches prove nothing: "
            + ", ".join(clean_failed)
        )
    return 1 if bad or stale or clean_failed else 0


if __name__ == "__main__":
    sys.exit(main())
