"""The shear rheology of a vesicle's saved frames: its particle stress per frame, and from it
the intrinsic viscosity and normal-stress difference (:mod:`mcvesicle.rheology`).

At each frame the membrane force f follows from the positions, the tension and the
material fields (eq. (2.12), :func:`mcvesicle.membrane.elastic_force`), batched over the
frames; the contact force of a suspension adds the moment the run records. The velocity
enters only through its strain moment ``int (u n^T + n u^T) ds``, which the run records at
each frame from the step's own membrane velocity (zero, and unused, when lambda = 1). All
are what the step solved for to the scheme's error: the step evaluates its operators on the
extrapolated geometry.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...config import Config
from ...geometry import Curve
from ...membrane import elastic_force
from ...rheology import force_moment

Array = NDArray[np.float64]

#: Frames per batch: bounds the temporaries of long runs at large N.
CHUNK = 256


def stress_series(config: Config, x: Array, y: Array, tension: Array, bending: Array,
                  spontaneous_curvature: Array, strain: Array, contact: Array
                  ) -> tuple[Array, Array]:
    """The particle stress Sigma about the centroid (frames, 2, 2) and the area (frames,) of
    a Trajectory's frames: from its ``x``, ``y``, ``tension``, ``bending`` and
    ``spontaneous_curvature``, (frames, N) each, the strain moment of the step's membrane
    velocity and the moment of its contact force at each frame, (frames, 2, 2) each. NaN
    where the tension is not known (t = 0) or a frame is not finite."""
    physics = config.physics
    stress, area = np.full((x.shape[0], 2, 2), np.nan), np.full(x.shape[0], np.nan)
    ok = (np.isfinite(tension).all(axis=1) & np.isfinite(x).all(axis=1)
          & np.isfinite(y).all(axis=1) & np.isfinite(strain).all(axis=(1, 2)))
    rows = np.flatnonzero(ok)
    for start in range(0, rows.size, CHUNK):
        r = rows[start:start + CHUNK]
        curve = Curve.from_points(x[r], y[r])
        force = elastic_force(curve, bending[r], spontaneous_curvature[r], tension[r],
                              np.full(r.size, physics.capillary))
        stress[r] = (force_moment(curve, force) + contact[r]
                     - (1.0 - physics.viscosity_ratio) * strain[r])
        area[r] = curve.area
    return stress, area
