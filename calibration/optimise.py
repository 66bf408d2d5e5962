"""Multi-objective calibration in the unit cube: NSGA-II front, compromise, identifiability.

* :func:`nsga2` - pymoo's NSGA-II (Deb et al. 2002) on a vectorised problem in ``[0, 1]^d``; keeps
  the non-dominated set of the final population and every evaluated point.
* :func:`knee_point` - the compromise on a two-objective front: on the front normalised to
  ``[0, 1]`` per objective, the point farthest from the straight line through the two extremes,
  on the side of the utopia point (Das 1999 "normal boundary" knee); for more objectives, or if
  no point lies below that line, the point nearest to the utopia point.
* :func:`identifiability` - which parameters the data pin down: the near-optimal set is every
  point with ``max_j F_j <= (1 + rel_tol) * best + abs_tol`` (``best`` the smallest such max over
  all points met); it is explored by adaptive random walks that only accept moves staying inside;
  each parameter's interval is the extent of that set along it, and the parameter is
  "identified" when the interval is narrower than ``width_fraction`` of its (unit-cube) range.
  The "objectives" may be implausibilities (``floor`` 3: calibration.pipeline.optimise_stage).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.optimize import minimize
from pymoo.termination import get_termination

from calibration.parameters import ParameterSpace


@dataclass(frozen=True)
class ParetoFront:
    """Non-dominated points (sorted by the first objective) and every evaluated point.

    ``U (p, d)`` unit-cube coordinates, ``F (p, n_obj)`` objectives; ``evaluated_U``,
    ``evaluated_F`` all the points NSGA-II evaluated, in order.
    """

    U: np.ndarray
    F: np.ndarray
    evaluated_U: np.ndarray
    evaluated_F: np.ndarray

    def knee(self) -> int:
        """Index of :func:`knee_point` of this front."""
        return knee_point(self.F)


class _UnitCubeProblem(Problem):
    """Only evaluates: ``objectives(U (k, d)) -> F (k, n_obj)``, and records what it saw."""

    def __init__(self, objectives: Callable, dim: int, n_obj: int):
        super().__init__(n_var=dim, n_obj=n_obj, xl=np.zeros(dim), xu=np.ones(dim), vtype=float)
        self.objectives = objectives
        self.seen_U, self.seen_F = [], []

    def _evaluate(self, X, out, *args, **kwargs):
        F = np.asarray(self.objectives(X), dtype=float)
        if F.shape != (X.shape[0], self.n_obj):
            raise ValueError(f"objectives returned shape {F.shape}, expected {(X.shape[0], self.n_obj)}")
        if not np.all(np.isfinite(F)):
            raise ValueError("objectives returned non-finite values")
        self.seen_U.append(np.array(X, dtype=float))
        self.seen_F.append(F)
        out["F"] = F


def nsga2(
    objectives: Callable,
    dim: int,
    pop_size: int = 100,
    generations: int = 200,
    seed: int = 0,
    n_obj: int = 2,
) -> ParetoFront:
    """Minimise ``objectives`` over ``[0, 1]^dim`` with NSGA-II.

    Parameters
    ----------
    objectives : callable
        ``U (k, dim) -> F (k, n_obj)``, vectorised over the population.
    dim, pop_size, generations, seed, n_obj : int
        pymoo defaults otherwise (SBX crossover, polynomial mutation, random initial sampling).

    Returns
    -------
    ParetoFront
        The non-dominated set of the final population, sorted by ``F[:, 0]``.
    """
    if dim < 1 or pop_size < 4 or generations < 1 or n_obj < 1:
        raise ValueError("need dim >= 1, pop_size >= 4, generations >= 1, n_obj >= 1")
    problem = _UnitCubeProblem(objectives, dim, n_obj)
    algorithm = NSGA2(pop_size=pop_size)
    termination = get_termination("n_gen", generations)
    result = minimize(problem, algorithm, termination, seed=seed, verbose=False)
    U = np.atleast_2d(result.X).reshape(-1, dim)
    F = np.atleast_2d(result.F).reshape(-1, n_obj)
    U, index = np.unique(U, axis=0, return_index=True)  # duplicates carry no information
    F = F[index]
    order = np.argsort(F[:, 0], kind="stable")
    return ParetoFront(U=U[order], F=F[order], evaluated_U=np.concatenate(problem.seen_U),
                       evaluated_F=np.concatenate(problem.seen_F))


def knee_point(F) -> int:
    """Index of the compromise point of a front ``F (p, n_obj)`` (rule in the module docstring)."""
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] < 1:
        raise ValueError(f"F must have shape (p >= 1, n_obj), got {F.shape}")
    if F.shape[0] == 1:
        return 0
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    G = (F - lo) / span  # normalised front, utopia at 0
    if F.shape[1] == 2:
        a, b = G[np.argmin(G[:, 0])], G[np.argmin(G[:, 1])]  # the two extremes
        direction = b - a
        length = np.hypot(*direction)
        if length > 0.0:
            # Signed distance to the line a-b, positive on the utopia side.
            normal = np.array([-direction[1], direction[0]]) / length
            if normal @ (np.zeros(2) - a) < 0.0:
                normal = -normal
            dist = (G - a) @ normal
            if dist.max() > 1e-12:
                return int(np.argmax(dist))
    return int(np.argmin(np.linalg.norm(G, axis=1)))


def _explore(objectives, inside, threshold, n_chains, n_steps, step, seed) -> np.ndarray:
    """Random walks confined to ``{U : max_j F_j(U) <= threshold}``; returns ``inside`` plus
    every accepted point.  Proposals are Gaussian with the covariance of the points accepted so
    far (adaptive Metropolis, Haario et al. 2001; refreshed every 10 steps), scaled to keep about
    a quarter accepted, so thin and elongated (correlated) sets are followed; one move in ten is
    isotropic with standard deviation ``step``.  Reflection keeps the walk in the unit cube."""
    rng = np.random.default_rng(seed)
    d = inside.shape[1]
    chains = inside[rng.integers(0, len(inside), size=n_chains)].copy()
    accepted = [inside]
    scale = 2.38 / np.sqrt(d)
    for t in range(n_steps):
        if t % 10 == 0:
            pool = np.concatenate(accepted)
            cov = np.cov(pool.T).reshape(d, d) if len(pool) > d else np.zeros((d, d))
            chol = np.linalg.cholesky(cov + (1e-4 * step) ** 2 * np.eye(d))
        z = rng.standard_normal(chains.shape)
        move = scale * z @ chol.T
        isotropic = rng.random(n_chains) < 0.1
        move[isotropic] = step * z[isotropic]
        proposal = chains + move
        proposal = 1.0 - np.abs(1.0 - np.abs(proposal))  # reflect at 0 and at 1
        proposal = np.clip(proposal, 0.0, 1.0)
        ok = np.asarray(objectives(proposal), dtype=float).max(axis=1) <= threshold
        chains[ok] = proposal[ok]
        accepted.append(proposal[ok])
        scale *= np.exp(np.mean(ok[~isotropic]) - 0.25) if np.any(~isotropic) else 1.0
    return np.concatenate(accepted)


@dataclass(frozen=True)
class Identifiability:
    """Result of :func:`identifiability`: per parameter the interval of the near-optimal set.

    ``low``, ``high`` are physical values, ``width`` the interval as a fraction of the bounds (in
    the transformed, i.e. log for log parameters, coordinate), ``identified`` is
    ``width < width_fraction``; ``best_U`` the minimax point, ``threshold`` the cut on
    ``max_j F_j``, ``n_points`` the size of the near-optimal sample.
    """

    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    width: np.ndarray
    identified: np.ndarray
    best_U: np.ndarray
    best: float
    threshold: float
    n_points: int
    width_fraction: float

    def table(self) -> str:
        """A plain-text table for reports."""
        rows = [f"{'parameter':<24} {'low':>12} {'high':>12} {'width':>7}  identified"]
        for name, lo, hi, w, ok in zip(self.names, self.low, self.high, self.width, self.identified,
                                       strict=True):
            rows.append(f"{name:<24} {lo:12.4g} {hi:12.4g} {w:7.1%}  {'yes' if ok else 'no'}")
        rows.append(f"near-optimal: max objective <= {self.threshold:.4g} (best {self.best:.4g}), "
                    f"{self.n_points} points; identified if width < {self.width_fraction:.0%}")
        return "\n".join(rows)


def identifiability(
    samples,
    space: ParameterSpace,
    objectives: Callable | None = None,
    rel_tol: float = 0.1,
    abs_tol: float = 0.0,
    width_fraction: float = 0.3,
    n_chains: int = 100,
    n_steps: int = 200,
    step: float = 0.05,
    seed: int = 0,
    floor: float = 0.0,
) -> Identifiability:
    """Intervals of the parameters over the near-optimal set (rule in the module docstring).

    Parameters
    ----------
    samples : ParetoFront or tuple (U (n, d), F (n, n_obj))
        Points already evaluated (for a front: the front and every evaluated point).
    space : ParameterSpace
        Maps the intervals to physical units.
    objectives : callable or None
        ``U (k, d) -> F (k, n_obj)``; when given, ``n_chains`` random walks of ``n_steps`` (see
        :func:`_explore`) start from the near-optimal samples and add every accepted point, so
        the set is explored beyond where the optimiser went.  Without it only ``samples`` are
        used, which can only under-state the intervals.
    rel_tol, abs_tol, width_fraction : float
        The near-optimal cut and the identification width (fraction of the bounds).
    floor : float
        The cut is at least this: ``max(floor, (1 + rel_tol) best + abs_tol)`` (e.g. 3 for an
        implausibility, whose set is then the points within 3 standard deviations).
    """
    if isinstance(samples, ParetoFront):
        U = np.concatenate([samples.U, samples.evaluated_U])
        F = np.concatenate([samples.F, samples.evaluated_F])
    else:
        U, F = (np.asarray(a, dtype=float) for a in samples)
    U, F = np.atleast_2d(U), np.atleast_2d(F)
    if U.shape[0] != F.shape[0] or U.shape[1] != space.dim:
        raise ValueError(f"samples U {U.shape} and F {F.shape} do not match a {space.dim}-D space")
    if rel_tol < 0 or abs_tol < 0 or not 0 < width_fraction <= 1:
        raise ValueError("need rel_tol >= 0, abs_tol >= 0 and 0 < width_fraction <= 1")
    g = F.max(axis=1)
    best_index = int(np.argmin(g))
    best = float(g[best_index])
    threshold = max(float(floor), (1.0 + rel_tol) * best + abs_tol)
    inside = U[g <= threshold]
    if objectives is not None:
        inside = _explore(objectives, inside, threshold, n_chains, n_steps, step, seed)
    lo_u, hi_u = inside.min(axis=0), inside.max(axis=0)
    width = hi_u - lo_u
    return Identifiability(
        names=space.names,
        low=space.from_unit(lo_u[None, :])[0],
        high=space.from_unit(hi_u[None, :])[0],
        width=width,
        identified=width < width_fraction,
        best_U=U[best_index],
        best=best,
        threshold=threshold,
        n_points=int(len(inside)),
        width_fraction=width_fraction,
    )
