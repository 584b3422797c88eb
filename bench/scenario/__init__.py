"""The scenario model, the bottom stage: scenario and family files (TOML) checked and
turned into frozen `Scenario` and `Family` objects, the same on every machine.

Owns: the scenario model and parser (`model`), obstacles over time (`obstacles`),
reference trajectories (`trajectory`), the success rule (`success`), the `[plant]`
table (`plant_spec`), the robot a file names (`robot_ref`), families, their
distributions and their seeded instances (`family`, `dists`, `expand`), the
names and seeds a call selects (`select`, `cases`), the TOML checker (`checker`), and the
shipped files in `scenarios/` and `families/`.  May import only the loose modules of
`bench` (errors, limits, tolerances), `methods.task` and `robots`.
"""
