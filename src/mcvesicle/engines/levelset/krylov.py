"""GMRES for an operator that is applied inexactly, more loosely as the residual falls.

Each application of the coupled step's operator (:mod:`.coupling`) is a viscous solve by
conjugate gradients, and the solves are most of a step's cost. GMRES does not need every
product A v_k to the final accuracy: Simoncini & Szyld (2003, SIAM J. Sci. Comput. 25, 454)
and Bouras & Fraysse (2005, SIAM J. Matrix Anal. Appl. 26, 660) showed that it still reaches
a residual of order epsilon when the k-th product is computed with an error up to about
epsilon / ||r_(k-1)||. The early products, made while the residual is large, must be
accurate; the late ones need not be. The k-th product is asked for to a relative accuracy

    eta_k = min(eta_max, eta_0 ||b|| / ||r_(k-1)||),

with eta_0 the accuracy of an exact product (the first is made with it) and ||r_(k-1)|| the
Arnoldi estimate of the residual. The true residual b - A x is computed at accuracy eta_0
when the estimate meets the tolerance; if that misses it, GMRES restarts from x. So a
relaxation that goes too far costs iterations, never accuracy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_triangular

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RelaxedGmresResult:
    """One solve of :func:`relaxed_gmres`."""

    solution: Array
    products: int  # applications of the operator, the true residuals' included
    converged: bool  # the true residual ||b - A x|| <= tol ||b||
    residual: float  # that relative residual, computed at accuracy eta_0


def relaxed_gmres(apply: Callable[[Array, float], Array], b: Array, x0: Array, tol: float,
                  accuracy: float, max_products: int = 80, loosest: float = 1e-5
                  ) -> RelaxedGmresResult:
    """Solve A x = b to ||b - A x|| <= tol ||b||, with ``apply(v, eta)`` returning A v to the
    relative accuracy eta (``accuracy`` = eta_0 for an exact product, ``loosest`` = eta_max;
    module docstring). Unrestarted GMRES (modified Gram-Schmidt, Givens rotations), restarted
    from the last iterate only when its true residual misses the tolerance."""
    norm_b = float(np.linalg.norm(b))
    target = tol * norm_b
    x = np.array(x0, dtype=np.float64)
    r = b - apply(x, accuracy)
    residual, products = float(np.linalg.norm(r)), 1
    while residual > target and products < max_products:
        x, used = _cycle(apply, r, residual, x, target, accuracy * norm_b, loosest,
                         max_products - products - 1)  # one product kept for the residual
        if used == 0:
            break
        r = b - apply(x, accuracy)
        residual, products = float(np.linalg.norm(r)), products + used + 1
    return RelaxedGmresResult(x, products, residual <= target,
                              residual / norm_b if norm_b else 0.0)


def _cycle(apply: Callable[[Array, float], Array], r: Array, beta: float, x: Array,
           target: float, scale: float, loosest: float, budget: int) -> tuple[Array, int]:
    """One GMRES cycle of at most ``budget`` products from x with residual r (norm beta):
    the new iterate and the products used. eta_k = min(loosest, scale / ||r_(k-1)||)."""
    if budget <= 0:
        return x, 0
    basis = np.empty((budget + 1, r.size))
    hess = np.zeros((budget + 1, budget))
    cos, sin = np.zeros(budget), np.zeros(budget)
    g = np.zeros(budget + 1)
    basis[0], g[0] = r / beta, beta
    estimate, k = beta, 0
    for k in range(budget):
        w = apply(basis[k], min(loosest, scale / estimate))
        for i in range(k + 1):  # modified Gram-Schmidt
            hess[i, k] = basis[i] @ w
            w = w - hess[i, k] * basis[i]
        h_next = float(np.linalg.norm(w))
        for i in range(k):  # the earlier rotations, then this column's own
            hess[i, k], hess[i + 1, k] = (cos[i] * hess[i, k] + sin[i] * hess[i + 1, k],
                                          -sin[i] * hess[i, k] + cos[i] * hess[i + 1, k])
        radius = float(np.hypot(hess[k, k], h_next))
        cos[k], sin[k] = hess[k, k] / radius, h_next / radius
        hess[k, k], g[k + 1], g[k] = radius, -sin[k] * g[k], cos[k] * g[k]
        estimate = abs(g[k + 1])
        breakdown = h_next <= 1e-14 * radius  # the space holds the solution
        if not breakdown:
            basis[k + 1] = w / h_next
        if estimate <= target or breakdown:
            break
    y = solve_triangular(hess[:k + 1, :k + 1], g[:k + 1])
    return x + basis[:k + 1].T @ y, k + 1
