"""mcvesicle: two-dimensional multicomponent vesicles in viscous flow.

Reduced-order theory (Gera, Salac & Spagnolie) and full simulation engines that check it.
The entry points a script needs (docs/api.md):

>>> import mcvesicle
>>> config = mcvesicle.parse_config({
...     "paper": {"eps": 0.01, "C": 1.0, "kappa_bar_over_C": 0.8},
...     "numerics": {"t_end": 12.566, "dt": 0.01}})
>>> ds = mcvesicle.run(config)                     # the theory engine (config.engine)
>>> ds.attrs["status"]
'complete'
>>> mcvesicle.classify(ds["time"], ds["inclination_angle"], discard=0.1).regime
'swinging'

- configure: :func:`load_config` (a TOML file), :func:`parse_config` (a dict);
- run: :func:`run` (the engine the configuration names), :func:`run_ensemble` (several,
  batched where the engine can);
- trajectories: :func:`read_trajectory`, :func:`write_trajectory` (NetCDF);
- classify: :func:`classify` (swinging, tumbling, trembling, tank-treading);
- sweep: :func:`load_sweep`, :func:`run_sweep` (a parameter grid on Dask);
- infer: :func:`read_observation`, :func:`infer` (membrane heterogeneity from an angle or
  pressure series).

The names load on first use, so ``import mcvesicle`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_ENTRY_POINTS = {
    "load_config": "config",
    "parse_config": "config",
    "run": "simulate",
    "run_ensemble": "simulate",
    "read_trajectory": "io",
    "write_trajectory": "io",
    "classify": "regimes",
    "load_sweep": "sweep",
    "run_sweep": "sweep",
    "read_observation": "inference.data",
    "infer": "inference.fit",
}

__all__ = [
    "__version__",
    "classify",
    "infer",
    "load_config",
    "load_sweep",
    "parse_config",
    "read_observation",
    "read_trajectory",
    "run",
    "run_ensemble",
    "run_sweep",
    "write_trajectory",
]

if TYPE_CHECKING:
    from .config import load_config, parse_config
    from .inference.data import read_observation
    from .inference.fit import infer
    from .io import read_trajectory, write_trajectory
    from .regimes import classify
    from .simulate import run, run_ensemble
    from .sweep import load_sweep, run_sweep


def __getattr__(name: str) -> Any:
    if name in _ENTRY_POINTS:
        value = getattr(importlib.import_module(f".{_ENTRY_POINTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mcvesicle' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
