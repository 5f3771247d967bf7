"""`hil-bench sweep SWEEP.toml --out DIR`: many bench runs over a grid and/or random draws, on Dask.

One responsibility per file:

- ``spec.py``      the sweep file: parse, validate (file:line errors), expand into points
- ``derive.py``    a point's input files: the base scenario, plant file and defaults file with
                   the point's values written in (style-preserving, tomlkit)
- ``check.py``     every point's files validated before anything starts, by the bench's own
                   loaders and by `governor-fw params check` (the firmware's own check)
- ``execute.py``   dask.distributed: the cluster, the task that runs one point through
                   `hil-bench run`, retries, the progress bar
- ``results.py``   DIR/results.csv (streamed, one row per run; restart reads it), results.parquet
- ``summary.py``   DIR/summary.md and its figures
- ``cli.py``       the command line
"""
