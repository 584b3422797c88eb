"""Scenario families (issue 12, item 1): a family file and a seed give one ordinary
scenario, the same text in every process; invalid draws are redrawn by the documented
rule; malformed files are one-line errors; `bench run` and `bench scenario` resolve them."""

from __future__ import annotations

import dataclasses
import hashlib
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.scenario import expand as family_expand
from mmbench.bench.scenario.expand import expand, instance_of
from mmbench.bench.scenario.family import (
    DRAW_TABLES,
    FAMILY_DIR,
    family_names,
    load_family,
    parse_family,
)
from mmbench.bench.scenario.model import initial_state, parse_scenario, scenario_names
from mmbench.bench.store import load_runs
from mmbench.bench.store.schema import PROVENANCE, TIMING
from mmbench.robots.model import load_robot

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = (
    "crossing_obstacles",
    "lines",
    "mixed_paths",
    "noisy_lines",
    "obstacle_field",
    "randomised_obstacles",
    "tiago_lines",
)
NEW = ("mixed_paths", "randomised_obstacles")  # issue 24: paths of any shape, randomised plants
# timing and provenance: the only columns two runs of one instance may differ in (and
# the file it was read from)
NOT_COMPARED = {*TIMING, *PROVENANCE, "trace", "scenario_source"}

TINY = """[family]
name = "tiny"
description = "a test family"
robot = "{robot}"
redraws = {redraws}

[draw.start]
x = {{ uniform = [0.5, 1.5] }}
y = 1.0
z = {z}

[draw.line]
heading = {{ uniform = [-1.0, 1.0] }}
length = 1.0
rise = 0.0

[draw.motion]
speed = 0.5
dt = 0.01
{extra}"""


def tiny(robot: str = "paper_mm", z: str = "0.2", redraws: int = 100, extra: str = "") -> str:
    return TINY.format(robot=robot, z=z, redraws=redraws, extra=extra)


def bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )


def test_the_shipped_families_are_registered_and_apart_from_the_scenarios():
    assert tuple(family_names()) == SHIPPED
    assert not set(family_names()) & set(scenario_names())
    for name in family_names():
        fam = load_family(name)
        assert fam.name == name and fam.description


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_same_family_and_seed_give_byte_identical_text_in_two_processes(name):
    a, b = (bench("scenario", name, "--seed", "7") for _ in range(2))
    assert a.returncode == b.returncode == 0, a.stderr
    assert a.stdout == b.stdout and a.stdout == instance_of(load_family(name), 7).text
    assert a.stdout.startswith(f"# instance 7 of family {name} (draw ")
    # the generator is seeded from sha256 of the name, never hash(): this pins the stream
    # a machine draws (and says when an edit of the family file changed its instances)
    assert hashlib.sha256(a.stdout.encode()).hexdigest()[:16] == PINNED[name]


# sha256 of instance 7's text, its first 16 hex digits: a changed draw rule or family file
# shows here first (the shipped families' instances never change)
PINNED = {
    "crossing_obstacles": "6cc7d83be06310d5",
    "lines": "3c07db7b104e607d",
    "mixed_paths": "3cc7c3cba6c75c12",
    "noisy_lines": "1d5866c989c219f6",
    "obstacle_field": "87958eafea08dbaa",
    "randomised_obstacles": "68c20fe073ff7943",
    "tiago_lines": "f0947b59b574713c",
}


@pytest.mark.parametrize("name", ("lines", *NEW))
def test_a_hundred_seeds_give_a_hundred_distinct_instances(name):
    fam = load_family(name)
    scs = [expand(fam, seed) for seed in range(100)]
    assert len({sc.sha256 for sc in scs}) == 100
    # distinct draws, not only text
    assert len({tuple(sc.reference.position(0.0)) for sc in scs}) == 100
    assert expand(fam, 5) == scs[5]  # and again the same


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_family_expands_to_valid_cheap_scenarios(name):
    fam = load_family(name)
    (robot_name,) = fam.robot.values  # one robot each
    robot = load_robot(robot_name)
    kinds, timings = set(), set()
    for seed in range(50):
        inst = instance_of(fam, seed)
        sc = inst.scenario
        kinds.add(type(sc.reference.path).__name__.lower())
        timings.add(sc.reference.timing)
        assert parse_scenario(inst.text, "again") == dataclasses.replace(sc, source="again")
        assert sc.name == name and sc.robot == robot_name and sc.description == fam.description
        # 5 to 10 s (a new family's paths: 4 to 12 s): campaigns stay cheap
        lo, hi = (400, 1200) if name in NEW else (500, 1000)
        assert lo <= sc.steps <= hi and sc.dt == 0.01
        initial_state(sc, robot)  # reachable
        start, end = sc.reference.position(0.0), sc.reference.position(sc.duration)
        for i, o in enumerate(sc.obstacles):
            for p, t in ((start, 0.0), (end, sc.duration)):  # a moving one: then
                assert np.linalg.norm(o.positions(t) - p) > sc.detection_radius(o)
            for other in sc.obstacles[:i]:
                assert (
                    np.linalg.norm(np.subtract(o.center, other.center)) >= o.radius + other.radius
                )
        if "obstacles" in fam.draws:
            count = fam.draws["obstacles"]["count"].values  # (n,) fixed, (lo, hi) drawn
            assert count[0] <= len(sc.obstacles) <= count[-1]
        assert sc.noise.active == ("noise" in fam.draws)
        assert sc.plant.exact == ("plant" not in fam.draws)
    assert kinds == set(fam.kind.values) and timings == set(fam.timing.values)  # each is drawn


def test_unreachable_draws_are_redrawn_from_the_same_generator(tmp_path):
    # TIAGo reaches start heights up to about 0.95 m from its home posture
    fam = parse_family(tiny("tiago", "{ uniform = [0.5, 1.4] }"), "tiny.toml")
    attempts = []
    for seed in range(20):
        inst = instance_of(fam, seed)
        assert inst.scenario.reference.path.start[2] <= 0.96
        attempts.append(inst.attempt)
        # the rule: draw after draw from the one generator, the first valid one kept
        rng = family_expand.family_rng("tiny", seed)
        robot = family_expand.draw_robot(fam, rng)
        texts = [
            family_expand.instance_text(fam, seed, a, family_expand.draw(fam, rng, robot))
            for a in range(1, inst.attempt + 1)
        ]
        assert texts[-1] == inst.text
    assert max(attempts) > 1 and 1 in attempts


def test_overlapping_or_enclosing_obstacles_are_redrawn():
    extra = """
[draw.obstacles]
count = 2
along = { uniform = [0.0, 1.0] }
offset = 0.0
height = 0.0
radius = 0.15
"""
    fam = parse_family(tiny(extra=extra), "tiny.toml")
    for seed in range(10):
        sc = expand(fam, seed)
        (a, b), path = sc.obstacles, sc.reference.path
        assert np.linalg.norm(np.subtract(a.center, b.center)) >= 0.3
        for o in (a, b):
            for p in (path.start, path.end):
                assert np.linalg.norm(np.subtract(o.center, p)) > 0.25


@pytest.mark.slow
@pytest.mark.parametrize(
    "z,extra,reason",
    [
        ("1.5", "", r"start: start height 1\.500 m is out of robot 'tiago'"),
        ("0.9", "", None),  # reachable: no error
        (
            "0.9",
            "\n[draw.obstacles]\ncount = 2\nalong = 0.5\noffset = 0.0\nheight = 0.0\n"
            "radius = 0.1\n",
            r"obstacles\[1\] overlaps obstacles\[0\]",
        ),
        (
            "0.9",
            "\n[draw.obstacles]\ncount = 1\nalong = 0.0\noffset = 0.0\nheight = 0.0\n"
            "radius = 0.1\n",
            r"obstacles\[0\]\.center = .*starts inside the safety sphere of the "
            r"trajectory's start",
        ),
    ],
)
def test_a_family_that_never_draws_a_valid_instance_is_a_clear_error(tmp_path, z, extra, reason):
    path = tmp_path / "tiny.toml"
    path.write_text(tiny("tiago", z, redraws=5, extra=extra))
    r = bench("scenario", str(path), "--seed", "7")
    if reason is None:
        assert r.returncode == 0 and r.stdout.startswith("# instance 7 of family tiny")
        return
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith(
        f"bench: error: {path}: family 'tiny', seed 7: no valid instance in 5 draws (the last: "
    )
    assert re.search(reason, r.stderr), r.stderr


BAD = [
    ('name = "tiny"', 'name = "Tiny"', r"family\.name = 'Tiny': must match"),
    ('robot = "paper_mm"', 'robot = "r2d2"', r"family\.robot = 'r2d2': unknown robot"),
    (
        "redraws = 100",
        "redraws = 0",
        r"family\.redraws = 0: must be a finite number in \[1, 10000\]",
    ),
    ("redraws = 100", "redraws = 2.5", r"family\.redraws = 2\.5: must be an integer"),
    ("redraws = 100", "redraws = 100\ncolour = 1", r"family\.colour = 1: unknown key \(allowed: "),
    (
        "y = 1.0",
        "y = { uniform = [2.0, 1.0] }",
        r"draw\.start\.y\.uniform = \[2\.0, 1\.0\]: needs lo <= hi",
    ),
    (
        "y = 1.0",
        "y = { normal = [0, 1] }",
        r"draw\.start\.y = .*must be a number or a table with one of",
    ),
    ("y = 1.0", 'y = "one"', r"draw\.start\.y = 'one': must be a number or a table"),
    (
        "y = 1.0",
        "y = { uniform = [0.0, 1e9] }",
        r"draw\.start\.y\.uniform\[1\] = 1000000000\.0: must be a finite number in \[-1000, 1000\] m",
    ),
    (
        "y = 1.0",
        "y = { choice = [] }",
        r"draw\.start\.y\.choice = \[\]: must be a list of 1 to 1000 numbers",
    ),
    ("y = 1.0\n", "", r"draw\.start\.y = None: required key is missing"),
    (
        "length = 1.0",
        "length = 0.0",
        r"draw\.line\.length = 0\.0: must be a finite number in \(0, 1000\] m",
    ),
    (
        "speed = 0.5",
        "speed = { uniform = [0.0, 1.0] }",
        r"draw\.motion\.speed\.uniform\[0\] = 0\.0: .*\(0, 100\] m/s",
    ),
    (
        "[draw.line]",
        "[draw.end]\nx = 1\ny = 1\nz = 1\n[draw.line]",
        r"draw = \['end', 'line', .*exactly one of \[draw\.end\] and \[draw\.line\]",
    ),
    (
        "[draw.motion]",
        "[draw.wind]\nx = 1\n[draw.motion]",
        r"draw\.wind = \{'x': 1\}: unknown key \(allowed: circle, end, line, motion, noise, "
        r"obstacles, plant, safety, start, trajectory, waypoints\)",
    ),
    (
        "dt = 0.01\n",
        "dt = 0.01\n[draw.obstacles]\ncount = { uniform = [0, 2] }\nalong = 0.5\noffset = 0\nheight = 0\nradius = 0.1\n",
        r"draw\.obstacles\.count = .*must be an integer",
    ),
    (
        "dt = 0.01\n",
        "dt = 0.01\n[template]\nsuccess = { rms = 1 }\n",
        r"template\.success\.rms = 1: unknown key",
    ),
    (
        "dt = 0.01\n",
        "dt = 0.01\n[template]\nsafety = { ee_radius = -1 }\n",
        r"template\.safety\.ee_radius = -1: must be a finite",
    ),
    (
        "dt = 0.01\n",
        'dt = 0.01\n[template]\ntiming = "fast"\n',
        r"template\.timing = 'fast': allowed: uniform, min_jerk",
    ),
    ("[family]", "[family\n", r"not valid TOML: "),
]


@pytest.mark.parametrize("old,new,fragment", BAD, ids=[b[2][:30] for b in BAD])
def test_a_malformed_family_file_is_one_line_naming_file_key_and_value(old, new, fragment):
    text = tiny()
    assert old in text
    with pytest.raises(ScenarioError) as info:
        parse_family(text.replace(old, new, 1), "fams/tiny.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("fams/tiny.toml: "), msg
    assert re.search(fragment, msg), msg


@pytest.mark.slow
def test_a_malformed_family_file_through_the_command_exits_2(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(tiny().replace("length = 1.0", "length = -1"))
    for args in (
        ["scenario", str(path)],
        [
            "run",
            "--method",
            "pinv_nullspace",
            "--scenario",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
    ):
        r = bench(*args)
        assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
        assert r.stderr.startswith(f"bench: error: {path}: draw.line.length = -1: must be")


def test_the_grammar_is_documented_with_the_shipped_tables():
    """docs/families.md has a row per drawn parameter of every shipped family, with the
    distribution as `Dist.describe` says it, and names every [draw.*] table."""
    doc = (ROOT / "docs" / "families.md").read_text()
    for table in (*DRAW_TABLES, "trajectory"):
        assert f"`[draw.{table}]`" in doc
    for name in SHIPPED:
        fam = load_family(name)
        drawn = [(f"{t}.{k}", d) for t, keys in fam.draws.items() for k, d in keys.items()]
        picks = {"trajectory.kind": fam.kind, "trajectory.timing": fam.timing}
        drawn += [(key, pick) for key, pick in picks.items() if pick.kind == "choice"]
        if fam.robot.kind == "choice":
            drawn.append(("family.robot", fam.robot))
        for key, dist in drawn:
            row = f"| `{name}` | `{key}` | {dist.describe()} |"
            assert row in doc, f"docs/families.md lacks {row}"


def test_bench_list_shows_the_families(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    families = out.split("\nfamilies:\n")[1].split("\nrobots:\n")[0].splitlines()
    assert [ln.split()[0] for ln in families] == list(SHIPPED)
    assert out.index("scenarios:") < out.index("families:") < out.index("robots:")


def test_bench_run_runs_a_family_instance_per_seed(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["run", "--method", "pinv_nullspace", "--scenario", "obstacle_field", "--seed", "0-2"]
    assert main([*args, "--out", str(out)]) == 0
    runs = load_runs(out).sort_values("seed")
    assert list(runs["scenario"]) == ["obstacle_field"] * 3 and list(runs["seed"]) == [0, 1, 2]
    fam = load_family("obstacle_field")
    assert list(runs["scenario_sha256"]) == [expand(fam, k).sha256 for k in range(3)]
    assert list(runs["scenario_source"]) == [
        f"bench/scenario/families/obstacle_field.toml seed {k}" for k in range(3)
    ]
    assert "the 3 seeds change nothing" not in capsys.readouterr().err


@pytest.mark.slow
def test_the_printed_instance_runs_to_the_same_row_as_the_family(tmp_path):
    text = bench("scenario", "obstacle_field", "--seed", "1").stdout
    path = tmp_path / "instance.toml"
    path.write_text(text)
    rows = []
    for i, scenario in enumerate(("obstacle_field", str(path))):
        out = tmp_path / f"out{i}"
        args = ["run", "--method", "pinv_nullspace", "--scenario", scenario, "--seed", "1"]
        assert main([*args, "--out", str(out)]) == 0
        (row,) = load_runs(out).to_dict("records")
        rows.append({k: None if pd.isna(v) else v for k, v in row.items() if k not in NOT_COMPARED})
    assert rows[0]["scenario"] == "obstacle_field" and rows[0]["seed"] == 1
    assert rows[0] == rows[1]


def test_max_steps_refuses_a_long_instance_and_never_redraws(capsys, tmp_path):
    sc = expand(load_family("lines"), 0)
    args = ["run", "--method", "pinv_nullspace", "--scenario", "lines", "--out", str(tmp_path)]
    assert main([*args, "--max-steps", "100"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bench: error: bench/scenario/families/lines.toml seed 0: duration = ")
    assert f"that is {sc.steps} steps; at most 100" in err


def test_names_are_resolved_with_families_in_the_message(capsys):
    from mmbench.bench.scenario.cases import resolve_cases

    with pytest.raises(
        UsageError,
        match=r"unknown scenario 'nope' \(scenarios: .*; families: "
        r"crossing_obstacles, lines, mixed_paths, noisy_lines, obstacle_field, "
        r"randomised_obstacles, tiago_lines;",
    ):
        resolve_cases("nope", (0,))
    assert main(["scenario", "line"]) == 2
    assert "'line' is a scenario, not a family" in capsys.readouterr().err
    cases = resolve_cases("line,lines,lines", (0, 1))
    assert [(c.scenario.name, c.seed, c.family) for c in cases] == [
        ("line", 0, None),
        ("line", 1, None),
        ("lines", 0, "lines"),
        ("lines", 1, "lines"),
    ]


def test_a_family_and_a_file_with_its_name_are_refused_together(tmp_path):
    from mmbench.bench.scenario.cases import resolve_cases

    path = tmp_path / "x.toml"
    path.write_text(instance_of(load_family("lines"), 0).text)
    with pytest.raises(UsageError, match="both have name = 'lines'"):
        resolve_cases(f"lines,{path}", (0,))


def test_shipped_family_files_are_in_their_folder():
    assert sorted(p.stem for p in FAMILY_DIR.glob("*.toml")) == list(SHIPPED)


def test_the_families_ship_in_the_wheel():
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "families/*.toml" in data["package-data"]["mmbench.bench.scenario"]
