"""`bench report`: what a results folder says, for people.  `build.build_report` is the
front door; the report is a list of blocks (`doc`) rendered to Markdown and HTML, made
of tables (`tables`, `headline`, `settings`, `perf`), campaign statistics (`campaign`,
`stats`, `profiles`), figures (`figures`, `run_figures`, `styles`), the scenario sections
(`scenario_section`), provenance (`intro`, `origin`) and `--compare` (`compare`).  Numbers
are printed by `formatting`.

Reads results only through `store`; may import `store` and `scenario`, never `run` (a
report never simulates) or `cli`.
"""
