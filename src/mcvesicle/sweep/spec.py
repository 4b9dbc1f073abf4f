"""Sweep files: a base configuration, the axes swept over it, and the grid they span.

A sweep file is TOML::

    [sweep]                      # optional
    name = "fig3b"
    batch = 1                    # BIM runs advanced together in one task (1: no batching)
    discard = 0.2                # fraction of each run dropped as transient in the summary

    [base]                       # a whole configuration, exactly what load_config accepts
    engine = "theory"
    [base.paper]
    eps = 0.01
    C = 1.0
    kappa_bar_over_C = 1.0
    [base.numerics]
    t_end = 12.566370614359172

    [axes]                       # dotted configuration keys, in grid order
    "paper.eps" = [0.01, 0.02, 0.04, 0.08]
    "paper.kappa_bar_over_C" = {start = 0.6, stop = 1.6, num = 6}

The grid is the Cartesian product of the axes in the order given (the first axis varies
slowest). ``paper.*`` axes are merged into the base ``[paper]`` table before it is expanded;
other axes are merged into the base as written, except that with a ``[paper]`` base a
``physics.*`` or ``membrane.*`` axis overrides the value the ``[paper]`` table expands to.
Every grid point is validated when the sweep is built, so a sweep never starts with an
invalid point; errors are :class:`~mcvesicle.errors.ConfigError` naming the field
(``axes.paper.eps: ...``).
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..config import Config, Float, Int, parse_config, read_toml
from ..errors import ConfigError
from .axes import RangeAxis, schema_error

__all__ = ["MAX_POINTS", "SweepSpec", "load_sweep", "parse_sweep"]

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)
_PAPER_DERIVED = ("physics", "membrane")  # tables a [paper] table expands into

Point = tuple[dict[str, Any], Config]

MAX_POINTS = 100_000
"""Largest grid a sweep file may span (every point is built and validated up front)."""


class _Options(BaseModel):
    model_config = _STRICT
    name: str = ""
    batch: Int = Field(default=1, ge=1, le=4096)
    discard: Float = Field(default=0.2, ge=0.0, lt=1.0)


class _SweepFile(BaseModel):
    """The structure of a sweep file (axes are checked one by one in :func:`parse_sweep`)."""

    model_config = _STRICT
    base: dict[str, Any]
    axes: dict[str, Any]
    sweep: _Options = _Options()


def _message(err: ValidationError, prefix: str = "") -> str:
    """One line naming the first error's field (``prefix`` + its location)."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"])
    msg = str(first["msg"]).removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    elif first["type"] == "missing":
        msg = "required field is missing"
    elif not isinstance(first.get("input"), dict | list):
        msg = f"{msg} (got {first.get('input')!r})"
    field = ".".join(p for p in (prefix, loc) if p)
    return f"{field}: {msg}" if field else msg


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the raw base table, the axes with their values, and the grid.

    ``axes`` maps each dotted key to its values, in grid order. ``points()`` gives every
    grid point as ``(params, config)``: ``params`` maps the axis keys to this point's values.
    """

    base: dict[str, Any]
    axes: dict[str, tuple[Any, ...]]
    name: str = ""
    batch: int = 1
    discard: float = 0.2  # of each run, as transient, before the summary classifies it
    _points: tuple[Point, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_points", tuple(self._build()))

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values of each axis; the grid has their product of points."""
        return tuple(len(v) for v in self.axes.values())

    def points(self) -> list[Point]:
        """Every grid point ``(params, config)``, the first axis varying slowest."""
        return [(dict(p), c) for p, c in self._points]

    def to_toml(self) -> str:
        """The sweep with every range written out as its list of values."""
        data: dict[str, Any] = {
            "sweep": {"name": self.name, "batch": self.batch, "discard": self.discard},
            "base": self.base,
            "axes": {k: list(v) for k, v in self.axes.items()},
        }
        return tomli_w.dumps(data)

    def _build(self) -> list[Point]:
        keys = list(self.axes)
        out: list[Point] = []
        for values in itertools.product(*self.axes.values()):
            params = dict(zip(keys, values, strict=True))
            out.append((params, self._config(params)))
        return out

    def _config(self, params: dict[str, Any]) -> Config:
        raw = copy.deepcopy(self.base)
        later: dict[str, Any] = {}
        for key, value in params.items():
            top = key.split(".", 1)[0]
            if "paper" in raw and top in _PAPER_DERIVED:
                later[key] = value  # overrides what the [paper] table expands to
            else:
                _merge(raw, key, value)
        try:
            config = parse_config(raw)
            return config.replace(later) if later else config
        except ConfigError as err:
            raise _point_error(str(err), params) from None


def _merge(data: dict[str, Any], dotted: str, value: Any) -> None:
    node = data
    *head, last = dotted.split(".")
    for i, key in enumerate(head):
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            where = ".".join(head[: i + 1])
            raise ConfigError(f"axes.{dotted}", f"base.{where} is not a table")
        node = child
    node[last] = copy.deepcopy(value)


def _point_error(message: str, params: dict[str, Any]) -> ConfigError:
    """Attribute a grid point's error to its axis when the message names one."""
    where = ", ".join(f"{k} = {v!r}" for k, v in params.items())
    for key in sorted(params, key=len, reverse=True):
        if message.startswith(f"{key}:"):
            return ConfigError(f"axes.{key}", f"{message[len(key) + 1:].strip()} at ({where})")
    return ConfigError(f"grid point ({where})", message)


def _axis_values(key: str, axis: Any) -> tuple[Any, ...]:
    """The values of one axis: a non-empty list, or a range table (see :mod:`.axes`)."""
    problem = schema_error(key)
    if problem is not None:
        raise ConfigError(f"axes.{key}", f"not a configuration key: {problem}")
    if isinstance(axis, dict):
        try:
            values = RangeAxis.model_validate(axis).values()
        except ValidationError as err:
            raise ConfigError("", _message(err, f"axes.{key}")) from None
    elif isinstance(axis, list):
        values = tuple(axis)
    else:
        raise ConfigError(
            f"axes.{key}",
            f"expected a list of values or a table {{start, stop, num, scale}}, "
            f"got {type(axis).__name__} {axis!r}",
        )
    if not values:
        raise ConfigError(f"axes.{key}", "an axis needs at least one value")
    seen: set[tuple[str, Any]] = set()
    for v in values:
        ident = _identity(v)
        if ident in seen:
            raise ConfigError(f"axes.{key}", f"value {v!r} is given twice")
        seen.add(ident)
    return values


def _identity(value: Any) -> tuple[str, Any]:
    """What makes two axis values the same (1 and 1.0 are one number; True is not 1)."""
    if isinstance(value, bool):
        return ("bool", value)
    if isinstance(value, int | float):
        return ("number", float(value))
    if isinstance(value, str):
        return ("str", value)
    return ("toml", json.dumps(value, sort_keys=True, default=str))


def parse_sweep(data: dict[str, Any]) -> SweepSpec:
    """Validate a sweep mapping (a parsed sweep file) and build every grid point."""
    try:
        raw = _SweepFile.model_validate(data)
    except ValidationError as err:
        raise ConfigError("", _message(err)) from None
    if not raw.axes:
        raise ConfigError("axes", "give at least one axis")
    axes = {key: _axis_values(key, axis) for key, axis in raw.axes.items()}
    size = math.prod(len(v) for v in axes.values())
    if size > MAX_POINTS:
        raise ConfigError("axes", f"the grid has {size} points, more than {MAX_POINTS}")
    for key in axes:
        if key.startswith("paper.") and "paper" not in raw.base:
            raise ConfigError(f"axes.{key}", "the base configuration has no [paper] table")
    return SweepSpec(base=raw.base, axes=axes, name=raw.sweep.name, batch=raw.sweep.batch,
                     discard=raw.sweep.discard)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (TOML); raise ConfigError with a one-line message."""
    return parse_sweep(read_toml(path, "sweep file"))
