"""The boundary-integral engine's step-size control (:class:`StepControl`).

Steps are dt 2^-level and time is counted in ticks of dt 2^-FINEST, so every step lands
exactly on the output times; the schemes the steps take are in :mod:`mcvesicle.schemes`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

#: Step sizes are dt 2^-level; time is counted in ticks of dt 2^-FINEST, exactly.
FINEST = 24


@dataclass(frozen=True)
class StepControl:
    """Dyadic step-size control on the drift of the conserved area and length.

    The steps are h = dt 2^-level, so that every step lands on the output times k dt and the
    preconditioner is renewed only when the level changes. The error of a step is

        e = max(|A^(n+1)/A^n - 1|, |L^(n+1)/L^n - 1|) / h,

    the drift rate of the two quantities the exact dynamics conserve (the estimator of
    Quaife & Biros, J. Comput. Phys. 2016, per unit strain, so that the drift at time T is
    at most ``tolerance`` T). A step with e > ``tolerance``, or a failed linear solve or
    non-finite positions, is rejected and retried at half the size, down to ``max_level``.
    If two halvings in a row each fail to lower e by ``FLOOR_GAIN`` (a time error of order
    p falls by 2^p), the drift is not a time error (it is the spatial error of N points):
    the step is accepted, the next step returns to the size the chain of halvings started
    from, and ``floor`` records that rate; the tolerance in force becomes
    max(tolerance, 2 floor). A step at ``max_level`` is accepted whatever its error, and an
    error above the limit there becomes the floor too (no halving is left to lower it).
    After any other accepted step the floor becomes min(``FORGET`` floor, e), or 0 once it
    no longer raises the limit: it follows the errors down and never rises without a new
    measurement, so the floor of a transient (an unresolved initial shape smoothing out in
    its first steps, at e ~ 7) cannot loosen the steps after it.

    After an accepted step the step doubles (level - 1) when the time is a multiple of the
    larger step and g e <= ``SAFETY`` limit, g being the larger of 2^order and the factor
    by which the last doubling raised the error (a stiff transient can raise it by more
    than 2^order; a doubling rejected on that account is then not retried at once); or
    after ``CALM`` steps without a rejection when e <= ``SAFETY`` limit or, above a floor,
    e <= limit (an error that does not scale with the step: the coarser step is tried, and
    rejected if its error shows it was a time error). With ``tolerance`` = 0 no step is
    rejected: the steps double at every aligned time from the first level to dt, and stay
    there (a start-up dt 2^-L, dt 2^-L, dt 2^-(L-1), ..., dt/2, then dt).
    """

    tolerance: float
    order: int
    max_level: int = 12
    SAFETY: ClassVar[float] = 0.5
    FLOOR_GAIN: ClassVar[float] = 1.2
    FORGET: ClassVar[float] = 0.98
    CALM: ClassVar[int] = 8

    def __post_init__(self) -> None:
        if not self.tolerance >= 0.0:
            raise ValueError(f"tolerance must be >= 0, got {self.tolerance}")
        if not 0 < self.max_level < FINEST:
            raise ValueError(f"max_level must lie in 1..{FINEST - 1}, got {self.max_level}")

    @property
    def adaptive(self) -> bool:
        return self.tolerance > 0.0

    def limit(self, floor: float) -> float:
        """The tolerance in force, given the spatial error rate ``floor`` met so far."""
        return max(self.tolerance, 2.0 * floor)

    def reject(self, error: float, level: int, failed: bool, stalls: int, floor: float
               ) -> bool:
        """Whether to retry the step at level + 1; ``stalls`` counts the halvings of this
        step in a row that did not lower its error (:meth:`stalled`)."""
        if not self.adaptive or level >= self.max_level:
            return False
        if failed:
            return True
        return error > self.limit(floor) and stalls < 2

    def forget(self, floor: float, error: float, stalls: int, level: int) -> float:
        """The floor after a step accepted at ``level`` with ``error`` after ``stalls``
        stalled halvings."""
        if stalls >= 2 or (level >= self.max_level and error > self.limit(floor)):
            return error  # what halving could not lower, or no halving was left to try
        floor = min(self.FORGET * floor, error)
        return floor if 2.0 * floor > self.tolerance else 0.0  # not in force: forgotten

    def stalled(self, error: float, rejected_error: float) -> bool:
        """Whether halving the step (from ``rejected_error``) failed to lower its error."""
        return 0.0 < rejected_error < np.inf and error > rejected_error / self.FLOOR_GAIN

    def coarser(self, error: float, level: int, ticks: int, floor: float, calm: int,
                growth: float = 0.0) -> bool:
        """Whether the next step may double (level - 1) after an accepted step at ``ticks``,
        ``calm`` accepted steps after the last rejection; ``growth`` is the factor by which
        the last doubling raised the error (0: none measured yet)."""
        if level == 0 or ticks % (1 << (FINEST - level + 1)):
            return False
        if not self.adaptive:
            return True
        limit = self.limit(floor)
        calm_limit = limit if limit > self.tolerance else self.SAFETY * limit  # above a floor
        return (max(2.0**self.order, growth) * error <= self.SAFETY * limit
                or (calm >= self.CALM and error <= calm_limit))
