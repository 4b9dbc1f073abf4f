"""A run's state as a flat dict of arrays (a checkpoint) and back.

A state is a dataclass whose fields are numpy arrays, Python scalars (float, int, str,
bool), lists of either, dicts of str to any of these, nested dataclasses, or None where
the field's type allows it. :func:`to_arrays` names each array by its path of fields
(``frames.time``, ``jets.phi.phi_x``); :func:`from_arrays` rebuilds the state from the
field types, so a state read back equals the one written bitwise.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from .frames import Frames

T = TypeVar("T")

_KEYS = "#keys"  # the entry holding a dict's keys, in order


def to_arrays(state: object, prefix: str = "") -> dict[str, np.ndarray]:
    """Every field of the dataclass ``state`` as an array named by its path, but those
    marked ``metadata={"checkpoint": False}`` (a cache rebuilt from the others)."""
    out: dict[str, np.ndarray] = {}
    for f in dataclasses.fields(state):  # type: ignore[arg-type]
        if not f.metadata.get("checkpoint", True):
            continue
        value = getattr(state, f.name)
        if isinstance(state, Frames) and isinstance(value, list):
            out[prefix + f.name] = state.stacked(f.name)  # new frames stacked only
        else:
            _put(out, prefix + f.name, value)
    return out


def _put(out: dict[str, np.ndarray], name: str, value: Any) -> None:
    if value is None:
        return
    if dataclasses.is_dataclass(value):
        out.update(to_arrays(value, name + "."))
    elif isinstance(value, dict):
        out[name + _KEYS] = np.array(list(value), dtype=str)
        for key, item in value.items():
            _put(out, f"{name}.{key}", item)
    elif isinstance(value, list):
        out[name] = np.stack(value) if value else np.zeros((0,))
    else:
        out[name] = np.asarray(value)


def from_arrays(cls: type[T], arrays: Mapping[str, np.ndarray], prefix: str = "") -> T:
    """The dataclass ``cls`` rebuilt from the arrays :func:`to_arrays` wrote; KeyError if
    one is missing."""
    hints = typing.get_type_hints(cls)
    values = {f.name: _get(hints[f.name], arrays, prefix + f.name)
              for f in dataclasses.fields(cls)  # type: ignore[arg-type]
              if f.init}
    return cls(**values)


def _present(arrays: Mapping[str, np.ndarray], name: str) -> bool:
    return name in arrays or name + _KEYS in arrays or any(
        key.startswith(name + ".") for key in arrays)


def _get(tp: Any, arrays: Mapping[str, np.ndarray], name: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        kinds = [a for a in args if a is not type(None)]
        if not _present(arrays, name):
            if len(kinds) < len(args):
                return None
            raise KeyError(name)
        return _get(kinds[0], arrays, name)
    if dataclasses.is_dataclass(tp):
        return from_arrays(tp, arrays, name + ".")  # type: ignore[arg-type]
    if origin is dict:
        return {str(key): _get(args[1], arrays, f"{name}.{key}")
                for key in arrays[name + _KEYS]}
    value = arrays[name]
    if origin is list:
        if value.shape == (0,):
            return []
        item = args[0]
        if typing.get_origin(item) is np.ndarray:
            return [v.copy() for v in value]
        return [item(v) for v in value]
    if origin is np.ndarray:
        return value.copy()
    return tp(value)
