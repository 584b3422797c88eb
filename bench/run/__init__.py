"""Making runs: one run (`single`: the loop that times `method.step`, integrates the plant
and records; `plant`, `plant_mismatch`; `interrupts`; `metrics`; the row, `row`), many
runs (`suite`: names, grid and resume resolved before the first run; `batch`: specs
through an executor, each row saved as it finishes; `executors/`: serial, process pool,
Dask) and `bench perf` (`perf`).

May import `store` and `scenario` (and the loose modules); never `report` or `cli`.
"""
