"""The scenario model, the bottom stage: scenario and family files (TOML) checked and
turned into frozen `Scenario` and `Family` objects, the same on every machine.

Owns: the scenario model and parser (`model`), obstacles over time (`obstacles`),
reference trajectories (`trajectory`), the success rule (`success`), the `[plant]`
table (`plant_spec`), families and their seeded instances (`family`, `expand`), the
names and seeds a call selects (`select`, `cases`), the TOML checker (`checker`), and the
shipped files in `scenarios/` and `families/`.  May import only the loose modules of
`bench` (errors, limits, tolerances), `methods.task` and `robots`.
"""
