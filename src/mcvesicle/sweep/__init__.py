"""Parameter sweeps: a grid of configurations run on a Dask cluster, with a summary table.

* :mod:`.spec`: the sweep file (a ``[base]`` configuration and ``[axes]``) and its grid;
* :mod:`.axes`: axis values (lists and exactly computed linear/log ranges);
* :mod:`.store`: run files named by configuration hash, and the summary table;
* :mod:`.plan`: which runs are pending and how they are grouped into tasks;
* :mod:`.tasks`: what a task does on a worker;
* :mod:`.execute`: :func:`run_sweep`, the cluster and the fault handling.

Example::

    from mcvesicle.sweep import as_grid, load_sweep, run_sweep

    spec = load_sweep("examples/sweeps/fig3b_quick.toml")
    summary = run_sweep(spec, "results/fig3b")      # also written to results/fig3b/summary.nc
    grid = as_grid(summary)                          # dims "paper.eps", "paper.kappa_bar_over_C"
"""

from .execute import SweepError, SweepProgress, run_sweep
from .progress import format_progress
from .spec import SweepSpec, load_sweep, parse_sweep
from .store import as_grid, build_summary, read_summary, run_id, run_path

__all__ = [
    "SweepError",
    "SweepProgress",
    "SweepSpec",
    "as_grid",
    "build_summary",
    "format_progress",
    "load_sweep",
    "parse_sweep",
    "read_summary",
    "run_id",
    "run_path",
    "run_sweep",
]
