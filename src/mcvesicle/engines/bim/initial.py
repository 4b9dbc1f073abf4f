"""Initial material points of a vesicle: exact reduced area, length 2 pi, material labels."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq
from scipy.special import ellipe

from ...config import Config
from ...geometry import (
    Curve,
    interpolate_periodic,
    resample_equal_arclength,
    shape_with_reduced_area,
)

Array = NDArray[np.float64]
_FINE = 1024  # the shape is built on this many points, then sampled


def ellipse_aspect(reduced_area: float) -> float:
    """Axis ratio q of the ellipse (cos t, q sin t) with the given reduced area.

    In closed form, area pi q and perimeter 4 E(1 - q^2) (the complete elliptic integral of
    the second kind), so R_A = pi^2 q / (4 E(1 - q^2)^2), solved for q to rounding.
    """
    if reduced_area >= 1.0:
        return 1.0

    def excess(q: float) -> float:
        return float(np.pi**2 * q / (4.0 * ellipe(1.0 - q * q) ** 2)) - reduced_area

    return float(brentq(excess, 1e-4, 1.0, xtol=1e-15, rtol=1e-15))


def _ellipse(aspect: float, inclination: float, t: Array) -> tuple[Array, Array]:
    """The ellipse (cos t, q sin t) turned by ``inclination``, at parameter values t."""
    x0, y0 = np.cos(t), aspect * np.sin(t)
    c, s = np.cos(inclination), np.sin(inclination)
    return c * x0 - s * y0, s * x0 + c * y0


def _modes(config: Config) -> tuple[Array, Array]:
    phi0 = config.initial.inclination
    direction: dict[int, tuple[float, float]] = {2: (np.cos(2 * phi0), np.sin(2 * phi0))}
    for m in config.initial.shape:
        p, q = direction.get(m.mode, (0.0, 0.0))
        direction[m.mode] = (p + m.amplitude * np.cos(m.phase), q - m.amplitude * np.sin(m.phase))
    x, y, _ = shape_with_reduced_area(config.physics.reduced_area, direction, _FINE)
    return x, y


def initial_points(config: Config, n: int | None = None) -> tuple[Array, Array, Array]:
    """(x, y, label) of the N (``numerics.points`` unless given) material points.

    Points are equispaced in arclength (``numerics.spacing = "arclength"``) or in the shape's
    own parameter (polar angle for "modes", ellipse angle for "ellipse"). The material label
    of a point is its polar angle about the centroid at t = 0 (the paper's theta in
    B(s(theta))/<B> = 1 + eps kappa(theta)); the curve has length 2 pi and the configured
    reduced area, exactly up to rounding, and its centroid at ``initial.center``.
    """
    n = n or config.numerics.points
    alpha = 2.0 * np.pi * np.arange(n) / n
    if config.initial.kind == "ellipse":
        aspect = ellipse_aspect(config.physics.reduced_area)
        if config.numerics.spacing == "arclength":
            fine_t = 2.0 * np.pi * np.arange(_FINE) / _FINE
            fine = Curve.from_points(*_ellipse(aspect, 0.0, fine_t))
            alpha = resample_equal_arclength(fine, n)
        xs, ys = _ellipse(aspect, config.initial.inclination, alpha)  # evaluated exactly
    else:
        x, y = _modes(config)
        if config.numerics.spacing == "arclength":
            alpha = resample_equal_arclength(Curve.from_points(x, y), n)
        xs, ys = interpolate_periodic(x, alpha), interpolate_periodic(y, alpha)
    curve = Curve.from_points(xs, ys)
    scale = 2.0 * np.pi / float(curve.length)
    cx, cy = curve.centroid
    xs, ys = scale * (xs - cx), scale * (ys - cy)
    label = np.unwrap(np.arctan2(ys, xs))
    label -= 2.0 * np.pi * np.floor(label[0] / (2.0 * np.pi) + 0.5)
    return xs + config.initial.center[0], ys + config.initial.center[1], label
