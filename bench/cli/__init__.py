"""The `bench` command, the top stage: parse the command line, turn each user mistake into
one line and exit code 2, call the stage that does the work and print its outcome.

Owns: the entry point (`console`), the parser and subcommands (`main`, `scenario_cmd`),
the option values only the command parses (`options`), and what `bench run` prints when
it is done (`summary`).  May import every other stage; nothing imports it.
"""
