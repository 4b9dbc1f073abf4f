"""GMRES with products made more loosely as the residual falls (engines/levelset/krylov.py)."""

from __future__ import annotations

import itertools

import numpy as np

from mcvesicle.engines.levelset.krylov import relaxed_gmres


def nonnormal_system(n: int = 200, seed: int = 0):
    rng = np.random.default_rng(seed)
    a = np.eye(n) + 0.4 * rng.standard_normal((n, n)) / np.sqrt(n) + np.diag(
        np.linspace(0.0, 2.0, n))
    return a, rng.standard_normal(n), rng


def test_exact_products_give_the_solution_to_the_tolerance():
    a, b, _ = nonnormal_system()
    result = relaxed_gmres(lambda v, eta: a @ v, b, np.zeros(b.size), 1e-10, 1e-11)
    exact = np.linalg.solve(a, b)
    assert result.converged
    assert result.residual <= 1e-10
    assert np.linalg.norm(b - a @ result.solution) <= 1e-10 * np.linalg.norm(b)
    # The solution error is bounded by the condition number times the residual.
    assert np.linalg.norm(result.solution - exact) <= np.linalg.cond(a) * 1e-10 * np.linalg.norm(
        exact)


def test_products_with_errors_of_the_asked_size_still_reach_the_tolerance():
    """Every product carries an error of exactly the relative size it was asked for, in a
    random direction. The asked accuracy loosens from eta_0 to the cap as the residual
    falls, and the true residual still meets the tolerance, in at most two products more
    than with exact products (measured: 26 against 24, one restart)."""
    a, b, rng = nonnormal_system()
    asked: list[float] = []

    def noisy(v, eta):
        asked.append(eta)
        e = rng.standard_normal(v.size)
        return a @ v + eta * np.linalg.norm(a @ v) * e / np.linalg.norm(e)

    exact = relaxed_gmres(lambda v, eta: a @ v, b, np.zeros(b.size), 1e-10, 1e-11)
    result = relaxed_gmres(noisy, b, np.zeros(b.size), 1e-10, 1e-11, loosest=1e-4)
    assert result.converged
    assert np.linalg.norm(b - a @ result.solution) <= 1e-10 * np.linalg.norm(b)
    assert result.products <= exact.products + 2
    assert asked[0] == asked[1] == asked[-1] == 1e-11  # the true residuals, and the first
    # product from x0 = 0, whose residual is b: exact products
    assert max(asked) == 1e-4
    rising = asked[1:asked.index(1e-4) + 1]
    assert len(rising) > 10
    assert all(later > earlier for earlier, later in itertools.pairwise(rising))


def test_a_relaxation_that_goes_too_far_restarts_and_still_meets_the_tolerance():
    """With products made to the cap 1e-2 regardless of what is asked (far looser than the
    residual allows), the Arnoldi estimate meets the tolerance while the true residual does
    not; GMRES restarts from the iterate and ends within the tolerance."""
    a, b, rng = nonnormal_system(seed=1)

    def careless(v, eta):
        e = rng.standard_normal(v.size)
        size = eta if eta < 1e-10 else 1e-2  # the true residual is made exactly
        return a @ v + size * np.linalg.norm(a @ v) * e / np.linalg.norm(e)

    exact = relaxed_gmres(lambda v, eta: a @ v, b, np.zeros(b.size), 1e-8, 1e-11)
    result = relaxed_gmres(careless, b, np.zeros(b.size), 1e-8, 1e-11, max_products=400)
    assert result.converged
    assert np.linalg.norm(b - a @ result.solution) <= 1e-8 * np.linalg.norm(b)
    assert result.products > exact.products + 1  # it needed more than one cycle


def test_a_budget_too_small_reports_no_convergence():
    a, b, _ = nonnormal_system()
    result = relaxed_gmres(lambda v, eta: a @ v, b, np.zeros(b.size), 1e-12, 1e-13,
                           max_products=5)
    assert not result.converged
    assert result.products == 5
    assert result.residual == np.linalg.norm(b - a @ result.solution) / np.linalg.norm(b)
