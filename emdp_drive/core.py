"""The generic, batched eMDP stitching core (paper Sec. 4): demonstrations, kernels, reset, step.

Nothing here knows about driving or games. A state is split into a *responsive* part ``s_r``
that a :class:`Kernel` simulates and an *unresponsive* part ``s_u`` that is replayed from a
demonstration. One :class:`StitchedSim` advances ``B`` independent slots at once::

    s_r[t+1] = kernel.step(s_r[t], s_u[t], a[t])          # simulate what we can
    s_u[t+1] = demo.unresponsive[i, t'+t+1]               # replay what we cannot
    r[t]     = sum of reward terms, e.g. -||W (s_r[t+1] - s_r,e[t+1])||   (Eq. 5)
    done     = any termination term  (App. D);  truncated at the episode's last step

Initial states (rho_0 of Sec. 4) are drawn uniformly over every (episode i, step t') that has at
least one step left, and the responsive state starts at the expert's ``s_r,e[i, t']``.

Randomness is counter based: slot ``b`` owns a 64-bit key derived from
``SeedSequence(seed).spawn(B)[b]`` and its k-th draw is ``splitmix64(key_b + k * golden)``. So the
draws of a slot depend only on the seed and the slot index, never on the other slots, and a batch
of resets needs no Python loop over slots.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ConfigError

__all__ = [
    "TERMINATION_PENALTY",
    "Demonstrations",
    "EpisodeArrays",
    "Kernel",
    "LogDistance",
    "RewardTerm",
    "StepResult",
    "StitchedSim",
    "TerminationTerm",
    "Transition",
    "counter_uniform",
    "reset_pins",
    "slot_keys",
]

ArrayTree = Mapping[str, np.ndarray]

TERMINATION_PENALTY = "termination_penalty"
"""Name of the reward term that charges a terminated episode for the steps it skipped."""
PENALTY_RULES = ("held", "last")
"""How :meth:`StitchedSim.termination_penalty` charges the skipped steps of a terminated episode
(the first is the default, what ``penalize_termination=True`` means)."""


def penalty_rule(penalize_termination: bool | str, owner: str) -> str | None:
    """The penalty rule that ``penalize_termination`` names: ``True`` -> ``"held"`` (the default),
    ``False`` -> None (no penalty), or ``"held"`` / ``"last"`` themselves; :class:`ConfigError`
    prefixed by ``owner`` for anything else."""
    if isinstance(penalize_termination, (bool, np.bool_)):
        return PENALTY_RULES[0] if penalize_termination else None
    if isinstance(penalize_termination, str) and penalize_termination in PENALTY_RULES:
        return penalize_termination
    raise ConfigError(
        f"{owner}: 'penalize_termination' must be True, False or one of "
        f"{', '.join(map(repr, PENALTY_RULES))}, got {penalize_termination!r}"
    )


# --------------------------------------------------------------------------------------------
# Demonstrations
# --------------------------------------------------------------------------------------------


class EpisodeArrays:
    """The sizes of a struct of episodes whose ``responsive`` is ``[E, T, R]`` (shared by
    :class:`Demonstrations` and the games' recordings)."""

    __slots__ = ()
    responsive: np.ndarray

    @property
    def num_episodes(self) -> int:
        """E, the number of episodes."""
        return int(self.responsive.shape[0])

    @property
    def max_length(self) -> int:
        """T, the padded episode length."""
        return int(self.responsive.shape[1])


@dataclass(frozen=True, slots=True)
class Demonstrations(EpisodeArrays):
    """E state-only demonstrations, padded to a common length T.

    The unresponsive part is stored per *source* so that many episodes can share one recording
    (every vehicle of a driving log can be the ego of its own episode without copying the
    others): episode ``e`` reads ``unresponsive[k][source[e], offset[e] + t]`` at its step ``t``.

    Attributes:
        responsive: ``[E, T, R]`` the expert's responsive state ``s_r,e`` at every step; padding
            past ``lengths[e]`` must be finite (it is never read).
        lengths: ``[E]`` int64, number of valid steps of each episode (>= 2: a start and a next).
        unresponsive: name -> ``[S, T_s, ...]`` arrays, the replayed part ``s_u``. Any trailing
            shape and dtype (vehicle boxes, a ball, a brick wall...).
        source: ``[E]`` int64, which source row each episode replays. Defaults to ``arange(E)``
            (then ``S == E``).
        offset: ``[E]`` int64, the source step that is the episode's step 0. Defaults to 0.
        episode_info: name -> ``[E, ...]`` per-episode constants handed to kernels and terms
            (e.g. the ego's box size).
        self_index: ``[E]`` int64 or None. When the responsive object is itself recorded in the
            source (a driving log holds the ego among all vehicles), the column
            ``self_index[e]`` of axis 2 of ``unresponsive[self_mask_key]`` is set False on every
            gather, so the logged expert is never replayed next to its simulated self.
        self_mask_key: the boolean presence array that ``self_index`` masks.
    """

    responsive: np.ndarray
    lengths: np.ndarray
    unresponsive: ArrayTree
    source: np.ndarray | None = None
    offset: np.ndarray | None = None
    episode_info: ArrayTree = field(default_factory=dict)
    self_index: np.ndarray | None = None
    self_mask_key: str = "valid"

    def __post_init__(self) -> None:
        responsive = np.asarray(self.responsive)
        lengths = np.asarray(self.lengths)
        if responsive.ndim != 3:
            raise ConfigError(
                f"Demonstrations: field 'responsive' must have shape [E, T, R], got {responsive.shape}"
            )
        num_episodes = responsive.shape[0]
        source = np.arange(num_episodes) if self.source is None else np.asarray(self.source)
        offset = (
            np.zeros(num_episodes, np.int64) if self.offset is None else np.asarray(self.offset)
        )
        object.__setattr__(self, "responsive", responsive)
        object.__setattr__(self, "lengths", lengths.astype(np.int64, copy=False))
        object.__setattr__(self, "source", source.astype(np.int64, copy=False))
        object.__setattr__(self, "offset", offset.astype(np.int64, copy=False))
        object.__setattr__(self, "unresponsive", dict(self.unresponsive))
        object.__setattr__(self, "episode_info", dict(self.episode_info))
        if self.self_index is not None:
            object.__setattr__(self, "self_index", np.asarray(self.self_index, np.int64))
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the field when the arrays are inconsistent."""
        assert self.source is not None and self.offset is not None  # set by __post_init__
        num_episodes, max_len = self.responsive.shape[:2]
        if num_episodes == 0:
            raise ConfigError("Demonstrations: no episodes; pass at least one demonstration")
        for name in ("lengths", "source", "offset"):
            value = getattr(self, name)
            if value.shape != (num_episodes,):
                raise ConfigError(
                    f"Demonstrations: field {name!r} must have shape [E]=({num_episodes},), "
                    f"got {value.shape}"
                )
        if np.any(self.lengths < 2):
            bad = int(np.flatnonzero(self.lengths < 2)[0])
            raise ConfigError(
                f"Demonstrations: episode {bad} has length {int(self.lengths[bad])}; an episode "
                "needs at least 2 steps (a start state and one next state). Drop it or use a "
                "longer window."
            )
        if np.any(self.lengths > max_len):
            raise ConfigError(
                "Demonstrations: field 'lengths' exceeds the padded length T of 'responsive'"
            )
        if not np.all(np.isfinite(self.responsive)):
            raise ConfigError(
                "Demonstrations: field 'responsive' holds NaN or inf; fill padding with finite values"
            )
        if not self.unresponsive:
            raise ConfigError(
                "Demonstrations: field 'unresponsive' is empty; give at least one array"
            )
        num_sources = None
        for key, array in self.unresponsive.items():
            array = np.asarray(array)
            if array.ndim < 2:
                raise ConfigError(
                    f"Demonstrations: unresponsive[{key!r}] must have leading [S, T] axes, got "
                    f"shape {array.shape}"
                )
            if num_sources is None:
                num_sources, source_len = array.shape[:2]
            elif array.shape[:2] != (num_sources, source_len):
                raise ConfigError(
                    f"Demonstrations: unresponsive[{key!r}] has leading axes {array.shape[:2]}, "
                    f"expected {(num_sources, source_len)} like the other arrays"
                )
        assert num_sources is not None
        if np.any(self.source < 0) or np.any(self.source >= num_sources):
            raise ConfigError(f"Demonstrations: field 'source' must index 0..{num_sources - 1}")
        if np.any(self.offset < 0) or np.any(self.offset + self.lengths > source_len):
            raise ConfigError(
                "Demonstrations: field 'offset' + 'lengths' runs past the end of the unresponsive "
                f"arrays (T_s = {source_len})"
            )
        if self.self_index is not None:
            mask = self.unresponsive.get(self.self_mask_key)
            if mask is None or np.asarray(mask).dtype != bool or np.ndim(mask) < 3:
                raise ConfigError(
                    f"Demonstrations: 'self_index' needs a bool [S, T, N] array "
                    f"unresponsive[{self.self_mask_key!r}]"
                )
            if (
                self.self_index.shape != (num_episodes,)
                or np.any(self.self_index < 0)
                or np.any(self.self_index >= np.shape(mask)[2])
            ):
                raise ConfigError("Demonstrations: 'self_index' must be [E] indices into axis 2")
        for key, array in self.episode_info.items():
            if np.shape(array)[:1] != (num_episodes,):
                raise ConfigError(
                    f"Demonstrations: episode_info[{key!r}] must have leading axis [E]={num_episodes}"
                )

    def gather_unresponsive(self, episode: np.ndarray, step: np.ndarray) -> dict[str, np.ndarray]:
        """The replayed state of episodes ``episode`` [B] at steps ``step`` [B]: name -> [B, ...]."""
        assert self.source is not None and self.offset is not None
        rows = self.source[episode]
        cols = self.offset[episode] + step
        out = {key: array[rows, cols] for key, array in self.unresponsive.items()}
        if self.self_index is not None:
            out[self.self_mask_key][np.arange(len(rows)), self.self_index[episode]] = False
        return out

    def num_start_pairs(self) -> int:
        """Number of (episode, start step) pairs with at least one step left: sum(lengths - 1)."""
        return int(np.sum(self.lengths - 1))


# --------------------------------------------------------------------------------------------
# Protocols
# --------------------------------------------------------------------------------------------


@runtime_checkable
class Kernel(Protocol):
    """The responsive kernel F_r: simulates the part of the state we can simulate.

    ``step`` is batched over B slots and must not modify its inputs.
    """

    def step(
        self, responsive: np.ndarray, unresponsive: Mapping[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Return ``s_r[t+1]`` [B, R] from ``s_r[t]`` [B, R], ``s_u[t]`` (name -> [B, ...]) and
        ``action`` ([B, A] or [B])."""
        ...


class Transition:
    """One batched transition, the input of every reward and termination term (read-only).

    Attributes:
        previous: ``[B, R]`` simulated responsive state before the step, ``s_r[t]``.
        responsive: ``[B, R]`` simulated responsive state after the step, ``s_r[t+1]``.
        expert: ``[B, R]`` the expert's responsive state at the same step, ``s_r,e[t+1]``.
            Given directly, or gathered on first access (then kept) from ``expert_rows``.
        unresponsive: name -> ``[B, ...]`` the replayed state at ``t+1``.
        action: the action ``[B, A]`` or ``[B]`` that was applied.
        episode: ``[B]`` int64 episode index of each slot.
        step: ``[B]`` int64 episode step after the transition (``t+1``).
        episode_info: name -> ``[B, ...]`` per-episode constants of each slot.

    Instead of ``expert``, a stepping simulation may pass ``expert_rows`` ``[E * T, R]`` (the
    demonstrations' responsive states, row ``e * T + t`` for episode ``e`` at step ``t``) and
    ``expert_index`` ``[B]`` int64 (each slot's row at ``t+1``, a snapshot taken at the step):
    then a term that reads a few components (:meth:`expert_columns`) gathers only those, and
    the full ``[B, R]`` row is gathered only when ``expert`` is read. A wide responsive state
    (a game's occupancy grid) makes that gather a large part of a step.
    """

    __slots__ = (
        "_expert",
        "_expert_index",
        "_expert_rows",
        "action",
        "episode",
        "episode_info",
        "previous",
        "responsive",
        "step",
        "unresponsive",
    )

    previous: np.ndarray
    responsive: np.ndarray
    unresponsive: Mapping[str, np.ndarray]
    action: np.ndarray
    episode: np.ndarray
    step: np.ndarray
    episode_info: Mapping[str, np.ndarray]
    _expert: np.ndarray | None
    _expert_rows: np.ndarray | None
    _expert_index: np.ndarray | None

    def __init__(
        self,
        previous: np.ndarray,
        responsive: np.ndarray,
        expert: np.ndarray | None,
        unresponsive: Mapping[str, np.ndarray],
        action: np.ndarray,
        episode: np.ndarray,
        step: np.ndarray,
        episode_info: Mapping[str, np.ndarray],
        *,
        expert_rows: np.ndarray | None = None,
        expert_index: np.ndarray | None = None,
    ) -> None:
        if expert is None and (expert_rows is None or expert_index is None):
            raise ConfigError(
                "Transition: give 'expert', or expert=None with 'expert_rows' and 'expert_index'"
            )
        set_ = object.__setattr__
        set_(self, "previous", previous)
        set_(self, "responsive", responsive)
        set_(self, "unresponsive", unresponsive)
        set_(self, "action", action)
        set_(self, "episode", episode)
        set_(self, "step", step)
        set_(self, "episode_info", episode_info)
        set_(self, "_expert", expert)
        set_(self, "_expert_rows", expert_rows)
        set_(self, "_expert_index", expert_index)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Transition is read-only: cannot set {name!r}")

    def __getstate__(self) -> dict[str, object]:
        return {name: getattr(self, name) for name in self.__slots__}

    def __setstate__(self, state: dict[str, object]) -> None:  # pickle and copy
        for name, value in state.items():
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return f"Transition(B={len(self.responsive)}, R={np.shape(self.responsive)[1:]})"

    @property
    def expert(self) -> np.ndarray:
        """``[B, R]`` the expert's responsive state at ``t+1`` (gathered once, then kept)."""
        if self._expert is None:
            assert self._expert_rows is not None and self._expert_index is not None
            object.__setattr__(self, "_expert", np.take(self._expert_rows, self._expert_index, 0))
        assert self._expert is not None
        return self._expert

    def expert_columns(self, columns: np.ndarray) -> np.ndarray:
        """``[B, C]`` the components ``columns`` [C] int64 of ``expert``, without gathering the
        other components when ``expert`` was not read yet (same values as
        ``expert[:, columns]``)."""
        if self._expert is not None or self._expert_rows is None:
            return self.expert[:, columns]
        assert self._expert_index is not None
        return self._expert_rows[self._expert_index[:, None], columns[None, :]]


@runtime_checkable
class RewardTerm(Protocol):
    """A named reward term: ``term(transition) -> [B] float64``; values are summed into r."""

    name: str

    def __call__(self, transition: Transition) -> np.ndarray: ...


@runtime_checkable
class TerminationTerm(Protocol):
    """A named termination term: ``term(transition) -> [B] bool``; any True ends the episode."""

    name: str

    def __call__(self, transition: Transition) -> np.ndarray: ...


@dataclass(frozen=True, slots=True)
class LogDistance:
    """Eq. 5: ``r = -scale * ||w * (s_r[t+1] - s_r,e[t+1])||_2`` per slot.

    Attributes:
        weights: ``[R]`` per-component weights (0 drops a component); None weighs all by 1.
        angular: ``[R]`` bool, components that are angles [rad] whose difference is wrapped to
            [-pi, pi) before weighting; None means none.
        scale: a positive multiplier on the distance.
        name: the key of this term in ``info``.
    """

    weights: tuple[float, ...] | None = None
    angular: tuple[bool, ...] | None = None
    scale: float = 1.0
    name: str = "log_distance"
    _keep: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)
    """``[C]`` int64 the nonzero-weight components when some weights are 0 (else None)."""
    _kept_weights: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)
    """``[C]`` float64 the weights of those components (``[R]`` when none is 0; None: no
    weights)."""
    _kept_angular: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)
    """``[C]`` bool the angular flags of those components (None: none is angular)."""

    def __post_init__(self) -> None:
        if self.weights is not None and not all(np.isfinite(w) and w >= 0 for w in self.weights):
            raise ConfigError(
                f"LogDistance: field 'weights' must be finite and >= 0, got {self.weights}"
            )
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ConfigError(f"LogDistance: field 'scale' must be > 0, got {self.scale}")
        keep, weights, angular = self._columns()
        object.__setattr__(self, "_keep", keep)
        object.__setattr__(self, "_kept_weights", weights)
        object.__setattr__(self, "_kept_angular", angular)

    def _columns(self) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """(kept components [C] or None, their weights or None, their angular flags or None)."""
        angular = None if self.angular is None else np.asarray(self.angular, bool)
        if self.weights is None:
            return None, None, angular
        # only the weighted components: a state of hundreds of components (a game grid)
        # often weighs a few, and the zero-weight ones add exact zeros to the sum
        weights = np.asarray(self.weights, np.float64)
        keep = np.flatnonzero(weights)
        if keep.size == weights.size:
            return None, weights, angular
        return keep, weights[keep], None if angular is None else angular[keep]

    def distance(self, simulated: np.ndarray, expert: np.ndarray) -> np.ndarray:
        """Weighted L2 distance [B] between two responsive states [B, R]."""
        simulated = np.asarray(simulated, np.float64)
        expert = np.asarray(expert, np.float64)
        if self._keep is not None:
            simulated, expert = simulated[:, self._keep], expert[:, self._keep]
        return self._kept_distance(simulated, expert)

    def _kept_distance(self, simulated: np.ndarray, expert: np.ndarray) -> np.ndarray:
        """:meth:`distance` of states already cut to the kept components [B, C]."""
        simulated = np.asarray(simulated, np.float64)
        expert = np.asarray(expert, np.float64)
        angular = self._kept_angular
        diff = simulated - expert
        if angular is not None and angular.any():
            diff[:, angular] = (diff[:, angular] + np.pi) % (2 * np.pi) - np.pi
        if self._kept_weights is not None:
            diff = diff * self._kept_weights
        return np.sqrt(np.einsum("br,br->b", diff, diff))

    def __call__(self, transition: Transition) -> np.ndarray:
        if self._keep is None:
            return -self.scale * self.distance(transition.responsive, transition.expert)
        # gather only the weighted components of the expert's state
        simulated = np.asarray(transition.responsive)[:, self._keep]
        return -self.scale * self._kept_distance(simulated, transition.expert_columns(self._keep))


# --------------------------------------------------------------------------------------------
# Counter-based per-slot randomness
# --------------------------------------------------------------------------------------------

# splitmix64's increment, multipliers and shifts (the last one keeps 53 bits for a float64),
# shared by the NumPy form below and the compiled loop of _draw_starts
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1, _MIX2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_SHIFTS = (np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11))
_ONE = np.uint64(1)


def _splitmix64(z: np.ndarray) -> np.ndarray:
    z = z.astype(np.uint64, copy=True)
    with np.errstate(over="ignore"):
        z = (z ^ (z >> _SHIFTS[0])) * _MIX1
        z = (z ^ (z >> _SHIFTS[1])) * _MIX2
    return z ^ (z >> _SHIFTS[2])


def _check_seed(seed: object) -> None:
    """ConfigError unless ``seed`` is None, a SeedSequence or an integer >= 0."""
    if seed is None or isinstance(seed, np.random.SeedSequence):
        return
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ConfigError(f"'seed' must be None or an integer >= 0, got {seed!r}")


def slot_keys(seed: int | np.random.SeedSequence | None, num_slots: int) -> np.ndarray:
    """``[B]`` uint64 keys, one per slot, from ``SeedSequence(seed).spawn(B)``."""
    _check_seed(seed)
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return np.array([child.generate_state(1, np.uint64)[0] for child in root.spawn(num_slots)])


RESET_OPTIONS = ("episode", "start")
"""The ``reset(options=...)`` keys every env of this library takes: pin rho_0's draw."""


def reset_pins(options: Mapping[str, Any] | None, owner: str) -> dict[str, int]:
    """The validated pins of ``reset(options=...)`` (driving and games alike): a mapping with
    only :data:`RESET_OPTIONS` keys, each an integer or None (= drawn). ConfigError otherwise,
    naming ``owner``, the key and the fix; the range is checked by the simulation."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ConfigError(
            f"{owner}.reset: 'options' must be a dict such as {{'episode': 0, 'start': 0}}, got "
            f"{type(options).__name__}"
        )
    unknown = sorted(str(key) for key in options if key not in RESET_OPTIONS)
    if unknown:
        raise ConfigError(
            f"{owner}.reset: unknown options {unknown}; the options are 'episode' and 'start'"
        )
    pins = {}
    for key in RESET_OPTIONS:
        value = options.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise ConfigError(
                f"{owner}.reset: option {key!r} must be an integer index, got {value!r}"
            )
        if not 0 <= int(value) < 2**62:
            raise ConfigError(f"{owner}.reset: option {key!r} must be >= 0, got {value}")
        pins[key] = int(value)
    return pins


def counter_uniform(keys: np.ndarray, counters: np.ndarray) -> np.ndarray:
    """Uniform floats in [0, 1) [B]: the ``counters[b]``-th draw of the stream keyed ``keys[b]``."""
    with np.errstate(over="ignore"):
        bits = _splitmix64(keys + counters.astype(np.uint64) * _GOLDEN)
    return (bits >> _SHIFTS[3]).astype(np.float64) * (1.0 / 9007199254740992.0)


def _draw_starts(slots, keys, draws, start_cumsum, start_total, lengths, episode, start):
    """:meth:`StitchedSim.sample_starts` as one loop (compiled with numba when installed;
    the same uint64 and float64 operations as :func:`counter_uniform`, so the same draws):
    for each of ``slots`` [D] int64, the ``draws[b]``-th uniform of stream ``keys[b]``
    ([B] uint64 each; ``draws`` advanced) picks the flat pair; writes ``episode`` / ``start``
    [D] int64. ``start_cumsum`` [E] int64 is ``cumsum(lengths - 1)``, ``start_total`` its
    last value."""
    for i in range(slots.shape[0]):
        b = slots[i]
        z = keys[b] + draws[b] * _GOLDEN
        z = (z ^ (z >> _SHIFTS[0])) * _MIX1
        z = (z ^ (z >> _SHIFTS[1])) * _MIX2
        z = z ^ (z >> _SHIFTS[2])
        uniform = np.float64(z >> _SHIFTS[3]) * (1.0 / 9007199254740992.0)
        draws[b] += _ONE
        flat = min(np.int64(uniform * start_total), start_total - 1)
        e = np.searchsorted(start_cumsum, flat, side="right")
        episode[i] = e
        start[i] = flat - (start_cumsum[e] - (lengths[e] - 1))


_COMPILED: dict[str, Any] = {}


def _draw_starts_compiled() -> Any:
    """The numba-compiled :func:`_draw_starts`, or None without numba (the NumPy path then
    draws the same starts). Compiled on first use, so importing the core does not load numba."""
    if "draw_starts" not in _COMPILED:
        try:  # the compiled form is optional
            import numba
        except ImportError:  # pragma: no cover - only without the "fast" extra
            _COMPILED["draw_starts"] = None
        else:
            _COMPILED["draw_starts"] = numba.njit(cache=True)(_draw_starts)
    return _COMPILED["draw_starts"]


class _LazyUnresponsive(Mapping[str, np.ndarray]):
    """``sim.unresponsive`` read on first access (a compiled step leaves it stale)."""

    __slots__ = ("_sim",)

    def __init__(self, sim: StitchedSim) -> None:
        self._sim = sim

    def __getitem__(self, key: str) -> np.ndarray:
        return self._sim.unresponsive[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._sim.unresponsive)

    def __len__(self) -> int:
        return len(self._sim.unresponsive)


# --------------------------------------------------------------------------------------------
# The batched stitched simulation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StepResult:
    """What :meth:`StitchedSim.step` returns; every array has leading axis B.

    Attributes:
        reward: ``[B]`` float64, sum of the reward terms.
        terminated: ``[B]`` bool, any termination term fired.
        truncated: ``[B]`` bool, the episode reached its last logged step (the absorbing set).
        reward_terms: term name -> ``[B]`` float64 value of that term.
        termination_terms: term name -> ``[B]`` bool flag of that term.
        transition: the transition the terms were evaluated on.
    """

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    reward_terms: dict[str, np.ndarray]
    termination_terms: dict[str, np.ndarray]
    transition: Transition


class StitchedSim:
    """B independent eMDP slots advanced together (paper Sec. 4).

    After :meth:`reset`, the state of slot ``b`` is ``responsive[b]`` (simulated) stitched with
    ``unresponsive`` (replayed, name -> [B, ...]) at episode ``episode[b]``, step ``step[b]``.
    :meth:`step` never resets by itself: call ``reset(mask)`` on the slots that finished.

    ``penalize_termination`` (on by default when there are termination terms): eMDP rewards
    are minus distances, so an episode that a termination term ends early would simply stop
    paying them, and crashing would pay. A terminated slot is therefore charged for every step
    it skipped (:meth:`termination_penalty`), reported as the reward term
    ``"termination_penalty"``: with ``"held"`` (``True``, the default) the log distance
    between its state held where it ended and the expert at each skipped step, so that ending
    early near an expert who then moves away costs exactly as much as standing still; with
    ``"last"`` its last reward again (the rule before December 2026, which such an agent can
    game: ``docs/training.md``). ``False`` turns it off, for rewards that can be positive.

    The transitions handed to the terms gather the expert's state lazily: ``_expert_rows``
    ``[E * T, R]`` is ``demos.responsive`` viewed as rows (row ``e * T + t``), and each step
    passes the slots' rows ``[B]`` so a term reading a few components gathers only those.
    """

    def __init__(
        self,
        demos: Demonstrations,
        kernel: Kernel,
        *,
        num_slots: int = 1,
        reward_terms: Sequence[RewardTerm] | None = None,
        termination_terms: Sequence[TerminationTerm] = (),
        seed: int | np.random.SeedSequence | None = None,
        penalize_termination: bool | str = True,
    ) -> None:
        rule = penalty_rule(penalize_termination, "StitchedSim")
        if not isinstance(demos, Demonstrations):
            raise ConfigError(
                f"StitchedSim: 'demos' must be Demonstrations, got {type(demos).__name__}"
            )
        if not callable(getattr(kernel, "step", None)):
            raise ConfigError(
                "StitchedSim: 'kernel' must have a step(responsive, unresponsive, action)"
            )
        if isinstance(num_slots, bool) or not isinstance(num_slots, (int, np.integer)):
            raise ConfigError(
                f"StitchedSim: 'num_slots' (num_envs) must be an integer >= 1, got "
                f"{type(num_slots).__name__} {num_slots!r}"
            )
        if int(num_slots) < 1:
            raise ConfigError(f"StitchedSim: 'num_slots' must be >= 1, got {num_slots}")
        self.demos = demos
        self.kernel = kernel
        self.num_slots = int(num_slots)
        self.reward_terms = tuple(reward_terms) if reward_terms is not None else (LogDistance(),)
        self.termination_terms = tuple(termination_terms)
        names = [t.name for t in self.reward_terms] + [t.name for t in self.termination_terms]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError(f"StitchedSim: term names must be unique, repeated: {duplicates}")
        self.penalize_termination = rule is not None and bool(self.termination_terms)
        self.penalty = rule if self.penalize_termination else None
        """The rule charging terminated slots (``"held"`` / ``"last"``), None when off."""
        if self.penalize_termination and TERMINATION_PENALTY in names:
            raise ConfigError(f"StitchedSim: the term name {TERMINATION_PENALTY!r} is reserved")

        cumulative = np.cumsum(demos.lengths - 1)
        self._start_cumsum = cumulative
        self._start_total = int(cumulative[-1])
        self._keys = slot_keys(seed, self.num_slots)
        self._draws = np.zeros(self.num_slots, np.uint64)

        batch = self.num_slots
        self.episode = np.zeros(batch, np.int64)
        self.step_index = np.zeros(batch, np.int64)
        self.start = np.zeros(batch, np.int64)
        self.responsive = np.zeros((batch,) + demos.responsive.shape[2:], demos.responsive.dtype)
        self._unresponsive: dict[str, np.ndarray] = {}
        self._unresponsive_stale = False
        # each replayed array as a [S * T_s, ...] view, so a step gathers into the buffers
        self._source_len = next(iter(demos.unresponsive.values())).shape[1]
        self._flat_unresponsive: dict[str, np.ndarray | None] = {}
        for key, array in demos.unresponsive.items():
            # np.take copies a strided input whole first: only contiguous arrays go flat
            # (the driving replay fields are strided views of one packed block)
            contiguous = isinstance(array, np.ndarray) and array.flags.c_contiguous
            flat = array.reshape((-1,) + array.shape[2:]) if contiguous else None
            self._flat_unresponsive[key] = flat
        self.episode_info: dict[str, np.ndarray] = {}
        self._needs_reset = np.ones(batch, bool)
        # the expert's states as [E * T, R] rows (a view when contiguous): row e * T + t
        self._expert_rows = np.reshape(demos.responsive, (-1,) + demos.responsive.shape[2:])
        self._max_length = demos.max_length

    @property
    def unresponsive(self) -> dict[str, np.ndarray]:
        """The replayed state of every slot at its current step: name -> ``[B, ...]``.

        A compiled caller may advance ``episode``/``step_index`` without writing these buffers
        (:meth:`mark_unresponsive_stale`); they are then gathered here, on first access."""
        if self._unresponsive_stale:
            self._unresponsive_stale = False
            self._gather_all()
        return self._unresponsive

    def _gather_all(self) -> None:
        """Write every slot's replayed state at its current step into the buffers, in place
        (``Demonstrations.gather_unresponsive`` without the temporaries)."""
        demos = self.demos
        assert demos.source is not None and demos.offset is not None
        episode = self.episode
        rows = demos.source[episode]
        cols = demos.offset[episode] + self.step_index
        index = rows * self._source_len + cols  # the row of (rows, cols) in a flat view
        for key, flat in self._flat_unresponsive.items():
            buffer = self._unresponsive[key]
            if flat is None:
                buffer[...] = demos.unresponsive[key][rows, cols]
            else:
                np.take(flat, index, axis=0, out=buffer, mode="clip")  # indices are in range
        if demos.self_index is not None:
            buffer = self._unresponsive[demos.self_mask_key]
            buffer[np.arange(self.num_slots), demos.self_index[episode]] = False
        self.after_gather(self._unresponsive)

    def after_gather(self, buffers: dict[str, np.ndarray]) -> None:
        """Called once every slot's replayed state is in ``buffers`` (name -> ``[B, ...]``),
        before a term or an observation reads it. The pure eMDP replays as logged and does
        nothing here; a subclass that replays some vehicles differently overwrites them in
        place (reactive replay: :class:`emdp_drive.envs.reactive.ReactiveSim`)."""

    def mark_unresponsive_stale(self) -> None:
        """Say that ``episode``/``step_index`` moved on and the replay buffers were not written."""
        if not self._unresponsive:
            raise ConfigError("StitchedSim: provide_buffers or reset before using the buffers")
        self._unresponsive_stale = True

    # -- reset ---------------------------------------------------------------------------------

    def sample_starts(self, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Draw (episode, start step) for the slots in ``mask`` [B] bool, uniform over all pairs."""
        slots = np.flatnonzero(mask)
        compiled = _draw_starts_compiled()
        if compiled is not None:
            episode, start = np.empty((2, slots.size), np.int64)
            compiled(
                slots,
                self._keys,
                self._draws,
                self._start_cumsum,
                self._start_total,
                self.demos.lengths,
                episode,
                start,
            )
            return episode, start
        uniform = counter_uniform(self._keys[slots], self._draws[slots])
        self._draws[slots] += np.uint64(1)
        flat = np.minimum((uniform * self._start_total).astype(np.int64), self._start_total - 1)
        episode = np.searchsorted(self._start_cumsum, flat, side="right")
        before = self._start_cumsum[episode] - (self.demos.lengths[episode] - 1)
        return episode, flat - before

    def reset(
        self,
        mask: np.ndarray | None = None,
        *,
        episode: np.ndarray | int | None = None,
        start: np.ndarray | int | None = None,
    ) -> np.ndarray:
        """Start new episodes in the slots of ``mask`` [B] bool (all slots when None).

        ``episode`` and ``start`` pin the (episode, start step) instead of drawing them from
        rho_0 (for evaluation on chosen scenarios); they broadcast over the reset slots.
        Returns the indices of the reset slots.
        """
        slots, new_episode, new_start = self.pick_starts(mask, episode=episode, start=start)
        if slots.size == 0:
            return slots
        self.episode[slots] = new_episode
        self.start[slots] = new_start
        self.step_index[slots] = new_start
        self.responsive[slots] = np.take(
            self._expert_rows, new_episode * self._max_length + new_start, axis=0
        )
        self._write_unresponsive(slots)
        self.write_episode_info(slots)
        self._needs_reset[slots] = False
        return slots

    def reset_mask(self, mask: np.ndarray | None) -> np.ndarray:
        """``mask`` [B] bool validated (all slots when None)."""
        mask = np.ones(self.num_slots, bool) if mask is None else np.asarray(mask, bool)
        if mask.shape != (self.num_slots,):
            raise ConfigError(f"StitchedSim.reset: 'mask' must have shape [B]=({self.num_slots},)")
        return mask

    def pick_starts(
        self,
        mask: np.ndarray | None,
        *,
        episode: np.ndarray | int | None = None,
        start: np.ndarray | int | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (slots [D], episode [D], start step [D]) that :meth:`reset` would begin: drawn
        from rho_0 (advancing the slots' streams), or the validated pins."""
        mask = self.reset_mask(mask)
        slots = np.flatnonzero(mask)
        if slots.size == 0:
            return slots, slots, slots
        if episode is None and start is None:
            new_episode, new_start = self.sample_starts(mask)
        else:
            new_episode = np.broadcast_to(
                np.asarray(0 if episode is None else episode, np.int64), slots.shape
            )
            new_start = np.broadcast_to(
                np.asarray(0 if start is None else start, np.int64), slots.shape
            )
            if np.any(new_episode < 0) or np.any(new_episode >= self.demos.num_episodes):
                raise ConfigError(
                    f"StitchedSim.reset: 'episode' must be in 0..{self.demos.num_episodes - 1}"
                )
            last_start = self.demos.lengths[new_episode] - 2
            if np.any(new_start < 0) or np.any(new_start > last_start):
                raise ConfigError(
                    "StitchedSim.reset: 'start' must leave at least one step: 0 <= start <= "
                    "lengths[episode] - 2"
                )
        return slots, new_episode, new_start

    def provide_buffers(self, buffers: Mapping[str, np.ndarray]) -> None:
        """Use caller-owned ``[B, ...]`` arrays (e.g. views of one packed block) as the replayed
        state buffers; must be called before the first reset and cover every unresponsive key."""
        if self._unresponsive:
            raise ConfigError("StitchedSim.provide_buffers: call it before the first reset")
        missing = set(self.demos.unresponsive) - set(buffers)
        if missing:
            raise ConfigError(f"StitchedSim.provide_buffers: no buffer for {sorted(missing)}")
        for key, array in self.demos.unresponsive.items():
            want = (self.num_slots,) + array.shape[2:]
            if buffers[key].shape != want or buffers[key].dtype != array.dtype:
                raise ConfigError(
                    f"StitchedSim.provide_buffers: buffer {key!r} must be {want} {array.dtype}"
                )
        self._unresponsive = dict(buffers)

    def _write_unresponsive(self, slots: np.ndarray) -> None:
        buffers = self.unresponsive  # gathers first if a compiled caller left them stale
        demos = self.demos
        flats = self._flat_unresponsive
        if buffers and demos.self_index is None and all(f is not None for f in flats.values()):
            # the flat [S * T_s, ...] views, as in _gather_all
            assert demos.source is not None and demos.offset is not None
            episode = self.episode[slots]
            index = demos.source[episode] * self._source_len + demos.offset[episode]
            index += self.step_index[slots]
            for key, flat in flats.items():
                assert flat is not None
                buffers[key][slots] = np.take(flat, index, axis=0)
            return
        fresh = self.demos.gather_unresponsive(self.episode[slots], self.step_index[slots])
        if not buffers:
            # first reset: allocate the full [B, ...] buffers once
            for key, value in fresh.items():
                buffers[key] = np.zeros((self.num_slots,) + value.shape[1:], value.dtype)
        for key, value in fresh.items():
            buffers[key][slots] = value

    def write_episode_info(self, slots: np.ndarray) -> None:
        """Copy the per-episode facts of the slots' (new) episodes into ``episode_info``."""
        if not self.episode_info:
            for key, value in self.demos.episode_info.items():
                value = np.asarray(value)
                self.episode_info[key] = np.zeros((self.num_slots,) + value.shape[1:], value.dtype)
        for key, value in self.demos.episode_info.items():
            self.episode_info[key][slots] = np.asarray(value)[self.episode[slots]]

    # -- step ----------------------------------------------------------------------------------

    @property
    def expert(self) -> np.ndarray:
        """``[B, R]`` the expert's responsive state at each slot's current step."""
        return np.take(self._expert_rows, self._expert_index(), axis=0)

    def termination_penalty(
        self, terminated: np.ndarray, reward_terms: Mapping[str, np.ndarray]
    ) -> np.ndarray:
        """``[B]`` what the rest of an episode that a termination ended is charged, for every
        step it skipped (0 for slots not terminated): with the ``"last"`` rule every reward term
        at its last value; with ``"held"`` each :class:`LogDistance` term between the
        responsive state held where it ended and the expert's state at that step (every other
        term at its last value: its future is unknown). Read after :meth:`step` has advanced
        ``responsive`` and ``step_index``; the one rule of the NumPy and the compiled steps and
        of the games (``docs/training.md``)."""
        penalty = np.zeros(self.num_slots, np.float64)
        terminated = np.asarray(terminated, bool)
        if not terminated.any():  # the common step: nothing to charge
            return penalty
        steps_left = self.demos.lengths[self.episode] - 1 - self.step_index
        slots = np.flatnonzero(terminated & (steps_left > 0))
        if slots.size == 0:
            return penalty
        left = steps_left[slots]
        if self.penalty == "last":  # summed as step sums them, then charged once per step
            total = np.zeros(self.num_slots, np.float64)
            for term in self.reward_terms:
                total += np.asarray(reward_terms[term.name], np.float64)
            penalty[slots] = total[slots] * left
            return penalty
        # every skipped (slot, step) pair: slot b held at its last state against the expert at
        # steps t + 1 .. length - 1 of its episode
        owner = np.repeat(np.arange(slots.size), left)
        first = np.cumsum(left) - left
        later = self.step_index[slots][owner] + 1 + (np.arange(owner.size) - first[owner])
        episode = self.episode[slots][owner]
        for term in self.reward_terms:
            if isinstance(term, LogDistance):
                # only the weighted components are gathered (a game state may hold hundreds)
                keep = term._keep
                if keep is None:
                    keep = np.arange(self.demos.responsive.shape[-1])
                held = self.responsive[slots][:, keep][owner]
                expert = self.demos.responsive[episode[:, None], later[:, None], keep[None, :]]
                cost = term.scale * term._kept_distance(held, expert)
                penalty[slots] -= np.bincount(owner, weights=cost, minlength=slots.size)
            else:
                penalty[slots] += np.asarray(reward_terms[term.name], np.float64)[slots] * left
        return penalty

    def end_episodes(self, mask: np.ndarray) -> None:
        """Mark the slots in ``mask`` [B] bool as finished (they must be reset before stepping),
        for a caller whose own terms ended them after a compiled step."""
        self._needs_reset |= np.asarray(mask, bool)

    def transition_after(self, previous: np.ndarray, action: np.ndarray) -> Transition:
        """The :class:`Transition` into the slots' current state from ``previous`` ``[B, R]``
        under ``action``, for a caller that advanced the slots itself (a compiled step): the
        replayed state is gathered only if a term reads it, the expert row likewise."""
        return self._transition(previous, action, _LazyUnresponsive(self))

    def _transition(
        self, previous: np.ndarray, action: np.ndarray, unresponsive: Mapping[str, np.ndarray]
    ) -> Transition:
        # the expert row is gathered when a term reads it (LogDistance reads a few columns)
        return Transition(
            previous=previous,
            responsive=self.responsive,
            expert=None,
            unresponsive=unresponsive,
            action=action,
            episode=self.episode,
            step=self.step_index,
            episode_info=self.episode_info,
            expert_rows=self._expert_rows,
            expert_index=self._expert_index(),
        )

    def _expert_index(self) -> np.ndarray:
        """``[B]`` int64 (fresh): each slot's row of ``_expert_rows``, ``episode * T + step``."""
        index = self.episode * self._max_length
        index += self.step_index
        return index

    @property
    def needs_reset_flags(self) -> np.ndarray:
        """The live ``[B]`` bool array behind :attr:`needs_reset`, for a compiled stepper that
        ends episodes in place (``DrivingTask``'s fused step); others read :attr:`needs_reset`."""
        return self._needs_reset

    @property
    def needs_reset(self) -> np.ndarray:
        """``[B]`` bool: the slot's episode ended (or never started); reset it before stepping."""
        return self._needs_reset.copy()

    @property
    def steps_left(self) -> np.ndarray:
        """``[B]`` steps until each slot's episode reaches its last logged step."""
        return self.demos.lengths[self.episode] - 1 - self.step_index

    def reseed(self, seed: int | np.random.SeedSequence | None) -> None:
        """Restart every slot's random stream from ``seed`` (as if constructed with it)."""
        self._keys = slot_keys(seed, self.num_slots)
        self._draws[:] = 0

    def step(self, action: np.ndarray, active: np.ndarray | None = None) -> StepResult:
        """Advance every slot by one step: simulate, replay, stitch, reward, terminate.

        ``active`` [B] bool restricts the step to some slots; the others keep their state and
        report reward 0 and no termination (used to repeat an action over several steps when some
        slots finish early). Active slots whose episode already ended must be reset first (a
        :class:`ConfigError` says so).
        """
        active_mask = None if active is None else np.asarray(active, bool)
        pending = self._needs_reset if active_mask is None else self._needs_reset & active_mask
        if np.any(pending):
            raise ConfigError(
                "StitchedSim.step: some slots finished (or were never reset); call reset(mask) on "
                "them before stepping"
            )
        previous = self.responsive
        responsive = np.asarray(self.kernel.step(previous, self.unresponsive, action))
        if responsive.shape != previous.shape:
            raise ConfigError(
                f"StitchedSim.step: kernel returned shape {responsive.shape}, expected {previous.shape}"
            )
        responsive = responsive.astype(previous.dtype, copy=False)
        if active_mask is None:
            self.step_index += 1
        else:
            responsive = np.where(active_mask[:, None], responsive, previous)
            self.step_index += active_mask
        self.responsive = responsive
        self._gather_all()
        self._unresponsive_stale = False
        transition = self._transition(previous, action, self.unresponsive)
        reward_terms = {t.name: np.asarray(t(transition), np.float64) for t in self.reward_terms}
        termination_terms = {
            t.name: np.asarray(t(transition), bool) for t in self.termination_terms
        }
        if active_mask is not None:
            for name, value in reward_terms.items():
                reward_terms[name] = np.where(active_mask, value, 0.0)
            for name, flag in termination_terms.items():
                termination_terms[name] = flag & active_mask
        reward = np.zeros(self.num_slots, np.float64)
        for value in reward_terms.values():
            reward += value
        terminated = np.zeros(self.num_slots, bool)
        for flag in termination_terms.values():
            terminated |= flag
        steps_left = self.demos.lengths[self.episode] - 1 - self.step_index
        truncated = steps_left <= 0
        if active_mask is not None:
            truncated &= active_mask
        if self.penalize_termination:
            penalty = self.termination_penalty(terminated, reward_terms)
            reward_terms[TERMINATION_PENALTY] = penalty
            reward = reward + penalty
        self._needs_reset |= terminated | truncated
        return StepResult(
            reward, terminated, truncated, reward_terms, termination_terms, transition
        )
