"""The saved frames of a run."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Frames:
    """One list per saved quantity, one entry per frame; an engine subclasses it with the
    quantities it saves (each a ``list`` field). Arrays are copied as they are added, so a
    frame never changes after it was saved."""

    time: list[float] = field(default_factory=list)

    def add(self, **values: object) -> None:
        """Append one frame: a value for every named quantity."""
        for name, value in values.items():
            getattr(self, name).append(value.copy() if isinstance(value, np.ndarray) else value)
