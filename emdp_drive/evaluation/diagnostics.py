"""eMDP fidelity diagnostics: empirical Wasserstein-1 (App. G), the value-error bound (Lemma 5.2)
and the one-step divergence between kernel-simulated and logged next states.

The paper bounds how far values in the eMDP can be from values in the true MDP by
``|V_M(s) - V_M^(s)| <= gamma L_R K_bar / ((1 - gamma)(1 - gamma L_bar))`` (Lemma 5.2 / I.1),
where ``K_bar`` is the largest one-step Wasserstein-1 distance between the two models' next-state
distributions, ``L_R`` the reward's Lipschitz constant and ``L_bar = min(L, L^)`` the smaller
Lipschitz constant of the two transition functions (the bound needs ``gamma L_bar < 1``).

Here ``K_bar`` is estimated from a log: at every logged vehicle step the expert action is
recovered with the kernel's inverse from the logged state ``s_t`` and the logged ``s_{t+1}``,
the kernel is stepped forward from ``s_t`` with it, and the simulated next state is compared
with the logged one. The kernel and the log are deterministic given ``(s, a)``, so each model's
next-state distribution is a Dirac and their Wasserstein-1 distance is the distance between the
two next states; ``K_bar`` is the largest of them. The pooled distance between the whole sets
of simulated and logged next states (App. G's estimator on samples) is reported as well.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linear_sum_assignment, linprog
from scipy.spatial.distance import cdist

from ..driving_log import DrivingLog
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..errors import ConfigError
from ..sources.detect import as_log

__all__ = [
    "FidelityResult",
    "one_step_divergence",
    "value_error_bound",
    "wasserstein_assignment",
    "wasserstein_lp",
]


def _as_samples(samples: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(samples, np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] == 0:
        raise ConfigError(
            f"{name}: samples must be a non-empty [m, d] (or [m]) array, got {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{name}: samples hold NaN or inf")
    return array


def wasserstein_lp(first: np.ndarray, second: np.ndarray) -> float:
    """Empirical Wasserstein-1 distance (Euclidean ground metric) by App. G's linear program.

    With the pooled samples ``S_1..S_{m+n}`` (``first`` ``[m, d]`` then ``second`` ``[n, d]``)
    and signed weights ``c_i = +1/m`` on the first set and ``-1/n`` on the second, the distance is
    ``max_a sum_i c_i a_i`` subject to ``|a_i - a_j| <= d(S_i, S_j)`` for all pairs: the
    Kantorovich-Rubinstein dual restricted to the samples (Eq. 18; the paper's 1/m form is the
    case m = n). ``a_0`` is pinned to 0 (the objective ignores a constant shift). Size: ``(m+n)^2``
    constraints, so this is for small sets (hundreds of samples).
    """
    a = _as_samples(first, "wasserstein_lp")
    b = _as_samples(second, "wasserstein_lp")
    if a.shape[1] != b.shape[1]:
        raise ConfigError(
            f"wasserstein_lp: sample dimensions differ ({a.shape[1]} vs {b.shape[1]})"
        )
    pooled = np.concatenate([a, b])
    total = pooled.shape[0]
    weights = np.concatenate([np.full(len(a), 1.0 / len(a)), np.full(len(b), -1.0 / len(b))])
    distance = cdist(pooled, pooled)
    rows, cols = np.nonzero(~np.eye(total, dtype=bool))  # a_i - a_j <= d_ij for every i != j
    count = rows.size
    matrix = sparse.coo_matrix(
        (
            np.concatenate([np.ones(count), -np.ones(count)]),
            (np.concatenate([np.arange(count), np.arange(count)]), np.concatenate([rows, cols])),
        ),
        shape=(count, total),
    ).tocsr()
    bounds = [(0.0, 0.0)] + [(None, None)] * (total - 1)
    result = linprog(
        -weights, A_ub=matrix, b_ub=distance[rows, cols], bounds=bounds, method="highs"
    )
    if not result.success:  # pragma: no cover - the LP is always feasible (a = 0) and bounded
        raise RuntimeError(f"wasserstein_lp: the linear program failed: {result.message}")
    return float(-result.fun)


def wasserstein_assignment(first: np.ndarray, second: np.ndarray) -> float:
    """Empirical Wasserstein-1 distance of two *equal-size* sample sets (Euclidean metric).

    With uniform weights on m points each, an optimal transport plan can be taken to be a
    permutation (Birkhoff), so the distance is the mean cost of the optimal assignment
    (``scipy.optimize.linear_sum_assignment``), exact and ``O(m^3)``.
    """
    a = _as_samples(first, "wasserstein_assignment")
    b = _as_samples(second, "wasserstein_assignment")
    if a.shape != b.shape:
        raise ConfigError(
            f"wasserstein_assignment: needs equal-size sets of equal dimension, got {a.shape} and "
            f"{b.shape}; use wasserstein_lp for unequal sizes"
        )
    cost = cdist(a, b)
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].mean())


def value_error_bound(
    gamma: float, reward_lipschitz: float, divergence: float, transition_lipschitz: float
) -> float:
    """Lemma 5.2: ``gamma L_R K_bar / ((1 - gamma)(1 - gamma L_bar))``.

    Args:
        gamma: discount in (0, 1).
        reward_lipschitz: L_R >= 0, the reward's Lipschitz constant (Eq. 5's log distance: 1).
        divergence: K_bar >= 0, the largest one-step Wasserstein-1 distance.
        transition_lipschitz: L_bar = min(L, L^) >= 0; must satisfy gamma * L_bar < 1.
    """
    for name, value in (
        ("gamma", gamma),
        ("reward_lipschitz", reward_lipschitz),
        ("divergence", divergence),
        ("transition_lipschitz", transition_lipschitz),
    ):
        if not np.isfinite(value):
            raise ConfigError(f"value_error_bound: {name!r} must be finite, got {value}")
    if not 0.0 < gamma < 1.0:
        raise ConfigError(f"value_error_bound: 'gamma' must be in (0, 1), got {gamma}")
    if reward_lipschitz < 0 or divergence < 0 or transition_lipschitz < 0:
        raise ConfigError(
            "value_error_bound: 'reward_lipschitz', 'divergence' and 'transition_lipschitz' must "
            "be >= 0"
        )
    if gamma * transition_lipschitz >= 1.0:
        raise ConfigError(
            f"value_error_bound: gamma * L_bar = {gamma} * {transition_lipschitz} = "
            f"{gamma * transition_lipschitz:.4g} must be < 1 (Lemma 5.2 needs L_bar in [0, 1/gamma)); "
            "use a smaller gamma or a smaller transition Lipschitz constant"
        )
    return (
        gamma
        * reward_lipschitz
        * divergence
        / ((1.0 - gamma) * (1.0 - gamma * transition_lipschitz))
    )


@dataclass(frozen=True, slots=True)
class FidelityResult:
    """One-step divergence between the kernel and a log.

    Attributes:
        distances: ``[M]`` distance [m] between the simulated and the logged next state of every
            vehicle step with a valid successor.
        simulated: ``[M, 4]`` kernel next states (x, y, heading, speed).
        logged: ``[M, 4]`` logged next states.
        reachable: ``[M]`` bool, the inverse action was within the kernel's limits.
        k_bar: the largest distance [m] (``K_bar`` of Lemma 5.1/5.2 without the sampling term).
        mean: the mean distance [m].
        pooled_w1: Wasserstein-1 [m] between the (sub-sampled) sets of simulated and logged next
            positions.
    """

    distances: np.ndarray
    simulated: np.ndarray
    logged: np.ndarray
    reachable: np.ndarray
    k_bar: float
    mean: float
    pooled_w1: float


def one_step_divergence(
    log: DrivingLog | str | os.PathLike[str],
    *,
    kernel: KinematicBicycle | None = None,
    match: str = "heading",
    heading_weight: float = 0.0,
    max_pooled: int = 400,
    seed: int = 0,
) -> FidelityResult:
    """Kernel-vs-log one-step divergence over every vehicle step of ``log`` (vectorised).

    For each vehicle and step t with t and t+1 valid: ``a = kernel.inverse(s_t, s_{t+1},
    match=match)``, ``s^_{t+1} = kernel.forward(s_t, a)`` and ``d = ||(dx, dy,
    heading_weight * dpsi)||`` between ``s^_{t+1}`` and the logged ``s_{t+1}``.

    Args:
        log: the recording, or a path :func:`~emdp_drive.sources.detect.load_log` reads.
        kernel: default a :class:`KinematicBicycle` with ``lf = lr`` = half the median vehicle
            length and the log's dt.
        match: the inverse's choice (see :meth:`KinematicBicycle.inverse`).
        heading_weight: metres per radian of heading error in the state distance (0: position).
        max_pooled: at most this many transitions (drawn with ``seed``) enter the pooled W1.
        seed: the sub-sampling seed.
    """
    log = as_log(log)
    if kernel is None:
        half = float(np.median(log.length[log.valid])) / 2
        kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=log.dt))
    if abs(kernel.params.dt - log.dt) > 1e-9:
        raise ConfigError(
            f"one_step_divergence: kernel dt {kernel.params.dt} s differs from the log dt {log.dt} s; "
            "build the kernel with BicycleParams(dt=log.dt)"
        )
    if not (np.isfinite(heading_weight) and heading_weight >= 0):
        raise ConfigError(
            f"one_step_divergence: 'heading_weight' must be >= 0, got {heading_weight}"
        )
    state = np.stack(
        [log.x, log.y, log.heading.astype(np.float64), log.speed.astype(np.float64)], axis=-1
    )  # [T, N, 4]
    pairs = log.valid[:-1] & log.valid[1:]
    if not pairs.any():
        raise ConfigError(
            "one_step_divergence: the log has no vehicle present at two consecutive steps"
        )
    current = state[:-1][pairs]
    logged = state[1:][pairs]
    inverse = kernel.inverse(current, logged, match=match)
    simulated = kernel.forward(current, inverse.action)
    dpsi = (simulated[:, 2] - logged[:, 2] + np.pi) % (2 * np.pi) - np.pi
    distances = np.sqrt(
        (simulated[:, 0] - logged[:, 0]) ** 2
        + (simulated[:, 1] - logged[:, 1]) ** 2
        + (heading_weight * dpsi) ** 2
    )
    rng = np.random.default_rng(seed)
    count = distances.size
    pick = (
        rng.choice(count, size=min(count, max_pooled), replace=False)
        if count > max_pooled
        else np.arange(count)
    )
    features = [0, 1]
    pooled = wasserstein_assignment(simulated[pick][:, features], logged[pick][:, features])
    return FidelityResult(
        distances=distances,
        simulated=simulated,
        logged=logged,
        reachable=inverse.reachable,
        k_bar=float(distances.max()),
        mean=float(distances.mean()),
        pooled_w1=pooled,
    )
