"""Maintainers' tools run as `python -m mmbench.bench.tools.<name>`: the generated blocks of
the README and docs (`readme_block`), the report checked in a real browser
(`report_screens`), and how campaign rankings differ from single-scenario ones
(`rank_compare`).  May import `run`, `report`, `store` and `scenario`; only `cli` is above.
"""
