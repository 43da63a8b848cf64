"""`TaskConfig`: every keyword of the driving task, in one frozen dataclass documented once.

:class:`~emdp_drive.envs.task.DrivingTask`, :class:`~emdp_drive.envs.gym_env.EgoReplayEnv`, the
vector envs (:mod:`emdp_drive.envs.sb3`, :mod:`emdp_drive.envs.vector`,
:mod:`emdp_drive.envs.sharded`) and a saved model's :class:`~emdp_drive.layout.TaskLayout` all
take their task settings as one :class:`TaskConfig`, or as its fields by keyword, merged by
:func:`task_config` (which names an unknown keyword and lists the valid ones). Only what is
not the task's stays an adapter's own argument: ``num_slots`` / ``num_envs``, ``render_mode``,
``view``, ``info_terms``...
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..core import RewardTerm, TerminationTerm
    from ..ego_kernel import EgoKernel
    from ..features import ObservationFeature
    from ..observation import ObservationConfig
    from .reactive import ReactiveReplay

__all__ = ["TASK_KEYWORDS", "TaskConfig", "task_config"]


@dataclass(frozen=True, slots=True)
class TaskConfig:
    """The driving task's settings: what is simulated, rewarded, observed and how it runs.

    Every field has the default the task has always had, so ``TaskConfig()`` is the default
    eMDP; ``DrivingTask(logs, config, num_slots=B)`` builds it over B slots and any field can
    also be given by keyword, ``DrivingTask(logs, config, steps_per_action=2)``
    (:func:`task_config`). Sequences are kept as tuples, ``meta_actions`` as a tuple of
    ``(acceleration, steering)`` pairs; the values are checked when a task is built.

    Attributes:
        ego: which road users are egos, chosen per log (:mod:`emdp_drive.egos`): None (each
            log's default ego), ``"interest"``, ``"moving"``, ``"all"``, ids or columns, ``{log:
            ids}``, one entry per log, or a predicate.
        kernel: the ego kernel (:class:`~emdp_drive.ego_kernel.EgoKernel`); None: a
            :class:`~emdp_drive.ego_kernel.KinematicBicycle` with ``lf = lr`` = half the median
            ego length and the log's dt. Its dt [s] must equal the logs' dt.
        reward_terms: the reward terms, summed; None: ``(state_log_distance(),)`` = Eq. 5 on
            (x [m], y [m], 20 heading [rad], speed [m/s]); ``(position_log_distance(),)`` for the
            paper's position-only distance.
        terminations: the termination terms, or-ed; None: ``(CollisionTermination(),)``
            (App. D); ``()`` for none.
        action: ``"continuous"`` (``Box([-1, 1]^2)`` -> acceleration [m/s^2], steering [rad]) or
            ``"discrete"`` (indices into ``meta_actions``).
        meta_actions: ``[M, 2]`` normalised actions in [-1, 1] of the discrete set; None:
            :data:`~emdp_drive.ego_kernel.META_ACTIONS`.
        steps_per_action: log steps simulated per action (>= 1; the action is held, rewards
            add up, flags or-ed).
        observation: the observation layout (:class:`~emdp_drive.observation.ObservationConfig`);
            None: the default one (lane features when every log carries its road).
        window: split long presences into episodes of ``window`` log steps (None: whole).
        stride: log steps between the starts of those episodes (None: ``window``).
        seed: the slots' random streams (rho_0 draws); None: fresh entropy.
        backend: ``"auto"`` (compiled when numba is installed and the kernel has a compiled
            form; terms outside :data:`~emdp_drive.envs.compiled_terms.COMPILED_TERMS` then run
            in NumPy beside it), ``"numba"`` (require it) or ``"numpy"``. Both give the same
            numbers; ``DrivingTask.backend`` says which one runs.
        penalize_termination: charge a terminated episode for every step it skipped, so
            crashing never pays: ``True`` / ``"held"`` (the default) its state held where it
            ended against the expert at each skipped step, ``"last"`` its last reward again,
            ``False`` nothing (see :class:`~emdp_drive.core.StitchedSim`).
        threads: threads of the compiled step (default 1, serial; at most
            ``NUMBA_NUM_THREADS``). More threads pay off only on cores nothing else uses: a
            parallel step waits for its slowest thread (see ``docs/driving_env.md``).
        features: observation features of your own (:class:`~emdp_drive.features.
            ObservationFeature`), appended after the built-in groups on either backend.
        reactive: :class:`~emdp_drive.envs.reactive.ReactiveReplay` to let replayed vehicles
            brake for an intruding ego along their logged paths and rejoin the log once clear
            (``docs/driving_env.md``); None (the default): the pure eMDP, every other vehicle
            exactly as logged.
    """

    ego: Any = None
    kernel: EgoKernel | None = None
    reward_terms: tuple[RewardTerm, ...] | None = None
    terminations: tuple[TerminationTerm, ...] | None = None
    action: str = "continuous"
    meta_actions: tuple[tuple[float, float], ...] | None = None
    steps_per_action: int = 1
    observation: ObservationConfig | None = None
    window: int | None = None
    stride: int | None = None
    seed: int | None = None
    backend: str = "auto"
    penalize_termination: bool | str = True
    threads: int = 1
    features: tuple[ObservationFeature, ...] = field(default=())
    reactive: ReactiveReplay | None = None

    def __post_init__(self) -> None:
        # sequences as tuples (a config is a value); anything else is left for the task to name
        for name in ("reward_terms", "terminations", "features"):
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
        if self.features is None:
            object.__setattr__(self, "features", ())
        meta = self.meta_actions
        if meta is not None and not isinstance(meta, str):
            try:
                array = np.asarray(meta, np.float64)
            except (TypeError, ValueError):
                return
            if array.ndim == 2:
                pairs = tuple(tuple(float(v) for v in row) for row in array)
                object.__setattr__(self, "meta_actions", pairs)

    def replace(self, **changes: Any) -> TaskConfig:
        """A copy with ``changes`` (task keywords; :class:`ConfigError` for an unknown one)."""
        return task_config(self, changes, "TaskConfig.replace")

    def non_default(self) -> dict[str, Any]:
        """The fields that differ from :class:`TaskConfig`'s defaults, by name (the keywords
        that rebuild this config from ``TaskConfig()``)."""
        out = {}
        for item in fields(self):
            value, default = getattr(self, item.name), item.default
            if value is default:
                continue
            try:
                same = bool(value == default)
            except (TypeError, ValueError):  # an array compares elementwise: it differs
                same = False
            if not same:
                out[item.name] = value
        return out


TASK_KEYWORDS: tuple[str, ...] = tuple(item.name for item in fields(TaskConfig))
"""The task keywords (:class:`TaskConfig`'s fields), in order."""


def task_config(
    config: TaskConfig | None,
    overrides: Mapping[str, Any],
    where: str,
    own: Iterable[str] = (),
) -> TaskConfig:
    """``config`` (None: ``TaskConfig()``) with the task keywords ``overrides`` applied.

    ``where`` names the caller in messages; ``own`` lists its own arguments, named beside the
    task keywords when a keyword is unknown. Raises :class:`ConfigError` for a ``config`` that
    is not a :class:`TaskConfig` and for an unknown keyword (naming it, the closest valid one,
    and every valid one)."""
    if config is None:
        config = TaskConfig()
    elif not isinstance(config, TaskConfig):
        raise ConfigError(
            f"{where}: 'config' must be an emdp_drive.TaskConfig or None, got "
            f"{type(config).__name__}; pass task keywords by name or as TaskConfig(...)"
        )
    unknown = [name for name in overrides if name not in TASK_KEYWORDS]
    if unknown:
        own = tuple(own)
        name = unknown[0]
        close = difflib.get_close_matches(name, (*TASK_KEYWORDS, *own), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        also = f"; {where}'s own: {', '.join(own)}" if own else ""
        raise ConfigError(
            f"{where}: unknown keyword {name!r}{hint}; the task keywords (emdp_drive.TaskConfig) "
            f"are {', '.join(TASK_KEYWORDS)}{also}"
        )
    return replace(config, **overrides) if overrides else config
