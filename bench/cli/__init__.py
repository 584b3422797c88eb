"""The `bench` command, the top stage: parse the command line, turn each user mistake into
one line and exit code 2, call the stage that does the work and print its outcome.

Owns: the entry point (`console`), the parser and dispatch (`main`), one module per
subcommand (`list_cmd`, `run_cmd`, `perf_cmd`, `report_cmd`, `scenario_cmd`: each has
NAME, SUMMARY, HELP, add_arguments and main), the option values only the command parses
(`options`), and what `bench run` and `bench perf` print (`summary`).  May import every
other stage; nothing imports it.
"""
