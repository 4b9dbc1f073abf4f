"""The public API: ``import mcvesicle`` is cheap and names every entry point a script needs;
their docstring examples run."""

from __future__ import annotations

import doctest
import importlib
import subprocess
import sys

import pytest

import mcvesicle

# Modules whose docstrings carry runnable examples of the public entry points.
EXAMPLES = ("mcvesicle", "mcvesicle.config", "mcvesicle.simulate", "mcvesicle.io",
            "mcvesicle.regimes", "mcvesicle.sweep.axes")


def test_the_api_names_every_entry_point():
    assert set(mcvesicle.__all__) == {"__version__", *mcvesicle._ENTRY_POINTS}
    for name in mcvesicle._ENTRY_POINTS:
        assert callable(getattr(mcvesicle, name)), name
    with pytest.raises(AttributeError, match="no attribute 'simulate_everything'"):
        mcvesicle.simulate_everything  # noqa: B018


def test_import_loads_no_engine():
    code = ("import sys, mcvesicle; print(sorted(m for m in sys.modules "
            "if m.startswith(('mcvesicle.', 'numpy', 'xarray', 'numba'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("name", EXAMPLES)
def test_docstring_examples_run(name: str):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0, result
