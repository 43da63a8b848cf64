"""The task layout a model was trained on, saved with the model and read back to evaluate it.

A policy only means something in the eMDP it was trained in: the observation vector it reads
(:class:`~emdp_drive.observation.ObservationConfig`), what its actions mean (the kernel's
:class:`~emdp_drive.ego_kernel.BicycleParams`, continuous or discrete, the meta-actions), how
long an action is held (``steps_per_action``) and what it was rewarded for (reward and
termination terms, kept for the record). :class:`TaskLayout` holds these;
:func:`~emdp_drive.baselines.training.save_model` and
:meth:`~emdp_drive.baselines.bc.BehaviourCloning.save` write it into every model file, and
:func:`load_policy` (used by ``emdp-drive eval``, ``examples/evaluate.py`` and the pytest
plugin's ``emdp_policy`` fixture) reads it back so the model is scored in its own task.

File format (version ``emdp_drive.TaskLayout/1``), one JSON object:

- in an SB3 ``.zip``: the member ``emdp_drive_layout.json`` (SB3's ``load`` ignores it);
- in a BC ``.pt``: the ``"layout"`` entry of the saved dict.

Keys: ``format``; ``observation`` (every ``ObservationConfig`` field, ``lane_features``
resolved to true/false); ``observation_size`` (F); ``kernel`` (every ``BicycleParams`` field;
``dt`` is replaced by the evaluated log's); ``action`` (``"continuous"`` / ``"discrete"``);
``meta_actions`` (``[M, 2]`` list or null); ``steps_per_action``; ``reward_terms`` and
``terminations`` (lists of ``{"name", "repr"}``, informational); ``penalize_termination``;
``features`` (the task's observation features after the built-in groups, each a record of
:func:`~emdp_drive.features.feature_spec`: built-in ones such as ``EgoHistory`` are rebuilt
by name; absent in older files = none); ``policy`` (null, or how the saved network acts on
the observation: ``{"kind": "residual", "reference": "idm", "scale": [a, s], "inputs":
[names]}``, the training recipe's residual on IDM over the named observation columns; with
``"reference": "bc"`` also ``reference_inputs`` (the columns BC reads) and
``reference_member`` (the zip member holding BC's network); see
:meth:`~emdp_drive.baselines.recipe.TrainedDriving.save`).
"""

from __future__ import annotations

import json
import os
import warnings
import zipfile
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .ego_kernel import BicycleParams
from .errors import ConfigError
from .features import feature_from_spec, feature_spec
from .observation import ObservationConfig

__all__ = [
    "LAYOUT_FORMAT",
    "LAYOUT_MEMBER",
    "SavedPolicy",
    "TaskLayout",
    "find_task",
    "load_policy",
    "read_layout",
]

LAYOUT_FORMAT = "emdp_drive.TaskLayout/1"
"""The ``format`` value of a layout written by this version."""

LAYOUT_MEMBER = "emdp_drive_layout.json"
"""The member of an SB3 ``.zip`` that holds the layout."""


@dataclass(frozen=True, slots=True)
class TaskLayout:
    """What a model needs of its eMDP to act as it was trained to.

    Attributes:
        observation: the observation layout (``lane_features`` resolved).
        observation_size: F, the length of the observation vector.
        kernel: the ego kernel's parameters (action scaling and limits); ``dt`` is the training
            log's and is replaced by each evaluated log's.
        action: ``"continuous"`` or ``"discrete"``.
        meta_actions: ``[M, 2]`` normalised actions of the discrete set, or None (continuous).
        steps_per_action: log steps one action is held.
        reward_terms: ``{"name", "repr"}`` of each reward term (for the record).
        terminations: ``{"name", "repr"}`` of each termination term (for the record).
        penalize_termination: terminated episodes were charged their skipped steps.
        features: records of the task's observation features (after the built-in groups).
        policy: how the saved network acts (None: on the whole observation), see the module.
    """

    observation: ObservationConfig
    observation_size: int
    kernel: BicycleParams
    action: str = "continuous"
    meta_actions: tuple[tuple[float, float], ...] | None = None
    steps_per_action: int = 1
    reward_terms: tuple[dict[str, str], ...] = ()
    terminations: tuple[dict[str, str], ...] = ()
    penalize_termination: bool = True
    features: tuple[dict[str, Any], ...] = ()
    policy: dict[str, Any] | None = None

    @classmethod
    def from_task(cls, task: Any) -> TaskLayout:
        """The layout of a :class:`~emdp_drive.envs.task.DrivingTask`."""
        sim = task.sim
        discrete = task.action_kind == "discrete"
        return cls(
            observation=task.observation_config,
            observation_size=int(task.observation_size),
            kernel=task.kernel.params,
            action=task.action_kind,
            meta_actions=(
                tuple((float(a), float(s)) for a, s in task.meta_actions) if discrete else None
            ),
            steps_per_action=int(task.steps_per_action),
            reward_terms=tuple(_term(t) for t in sim.reward_terms),
            terminations=tuple(_term(t) for t in sim.termination_terms),
            penalize_termination=bool(sim.penalize_termination),
            features=tuple(feature_spec(f) for f in getattr(task, "features", ())),
        )

    @classmethod
    def from_env(cls, env: Any) -> TaskLayout | None:
        """The layout of the driving task inside ``env`` (a gymnasium env, an SB3 VecEnv and
        their wrappers), or None when there is none (a game env)."""
        task = find_task(env)
        return None if task is None else cls.from_task(task)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the module docstring."""
        return {
            "format": LAYOUT_FORMAT,
            "observation": asdict(self.observation),
            "observation_size": self.observation_size,
            "kernel": asdict(self.kernel),
            "action": self.action,
            "meta_actions": None
            if self.meta_actions is None
            else [list(row) for row in self.meta_actions],
            "steps_per_action": self.steps_per_action,
            "reward_terms": [dict(t) for t in self.reward_terms],
            "terminations": [dict(t) for t in self.terminations],
            "penalize_termination": self.penalize_termination,
            "features": [dict(f) for f in self.features],
            "policy": None if self.policy is None else dict(self.policy),
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "layout") -> TaskLayout:
        """Read :meth:`to_dict`'s object; :class:`ConfigError` naming ``where`` and the field."""
        if not isinstance(data, dict) or data.get("format") != LAYOUT_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ConfigError(
                f"{where}: field 'format' is {found!r}, expected {LAYOUT_FORMAT!r}; the model "
                "was written by another emdp_drive version, retrain or re-save it"
            )
        try:
            observation = ObservationConfig(**_known(ObservationConfig, data["observation"]))
            kernel = BicycleParams(**_known(BicycleParams, data["kernel"]))
            meta = data.get("meta_actions")
            return cls(
                observation=observation,
                observation_size=int(data["observation_size"]),
                kernel=kernel,
                action=str(data["action"]),
                meta_actions=None if meta is None else tuple((float(a), float(s)) for a, s in meta),
                steps_per_action=int(data["steps_per_action"]),
                reward_terms=tuple(dict(t) for t in data.get("reward_terms", ())),
                terminations=tuple(dict(t) for t in data.get("terminations", ())),
                penalize_termination=bool(data.get("penalize_termination", True)),
                features=tuple(dict(f) for f in data.get("features") or ()),
                policy=None if data.get("policy") is None else dict(data["policy"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(
                f"{where}: malformed task layout ({type(exc).__name__}: {exc})"
            ) from None

    def build_features(self, where: str = "layout") -> tuple[Any, ...]:
        """The observation features the model was trained with, rebuilt (built-in ones only;
        :class:`ConfigError` naming a user feature)."""
        return tuple(feature_from_spec(spec, where) for spec in self.features)

    def columns(self, names: Any, where: str = "layout") -> np.ndarray:
        """The observation columns of ``names``: built-in feature names (``"speed"``, ...) or
        the name of a feature of :attr:`features` for all of its columns."""
        builtin = self.observation.feature_names()
        extra: dict[str, list[int]] = {}
        start = len(builtin)
        for spec in self.features:
            extra[str(spec["name"])] = list(range(start, start + int(spec["size"])))
            start += int(spec["size"])
        out: list[int] = []
        for name in names:
            if name in extra:
                out += extra[name]
            elif name in builtin:
                out.append(builtin.index(name))
            else:
                raise ConfigError(
                    f"{where}: field 'policy.inputs' names {name!r}, which the observation does "
                    f"not hold (features {list(extra)}); the file is damaged, re-save the model"
                )
        return np.array(out, np.int64)

    def evaluate_kwargs(self) -> dict[str, Any]:
        """Keywords of :func:`emdp_drive.evaluation.runner.evaluate` that rebuild this task."""
        return {
            "action": self.action,
            "observation": self.observation,
            "steps_per_action": self.steps_per_action,
            "kernel_params": self.kernel,
            "meta_actions": None if self.meta_actions is None else np.asarray(self.meta_actions),
        }

    def env_kwargs(self, dt: float | None = None) -> dict[str, Any]:
        """Keywords of :class:`~emdp_drive.envs.gym_env.EgoReplayEnv` / ``DrivingTask`` for this layout
        (the kernel with ``dt`` when given: the log's step)."""
        from .ego_kernel import KinematicBicycle

        params = self.kernel if dt is None else replace(self.kernel, dt=float(dt))
        out: dict[str, Any] = {
            "observation": self.observation,
            "kernel": KinematicBicycle(params),
            "action": self.action,
            "steps_per_action": self.steps_per_action,
        }
        if self.meta_actions is not None:
            out["meta_actions"] = np.asarray(self.meta_actions, np.float32)
        if self.features:
            out["features"] = self.build_features()
        return out

    def describe(self) -> str:
        """One line for messages: action, steering range, observation size and groups."""
        lanes = "on" if self.observation.lane_features else "off"
        return (
            f"{self.action} actions, steering ±{self.kernel.action_steer or self.kernel.max_steer:.3g} "
            f"rad, {self.steps_per_action} step(s) per action, {self.observation_size} "
            f"observation features (lane features {lanes})"
        )


def _term(term: Any) -> dict[str, str]:
    return {"name": str(getattr(term, "name", type(term).__name__)), "repr": repr(term)}


def _known(cls: type, values: Any) -> dict[str, Any]:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"{cls.__name__} has no field {unknown[0]!r}")
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}


def find_task(env: Any) -> Any:
    """The :class:`~emdp_drive.envs.task.DrivingTask` inside ``env``, through gymnasium wrappers
    (``.unwrapped``) and SB3 VecEnv wrappers (``.venv``); None when there is none."""
    from .envs.task import DrivingTask

    seen = 0
    while env is not None and seen < 32:
        task = getattr(env, "task", None)
        if isinstance(task, DrivingTask):
            return task
        unwrapped = getattr(env, "unwrapped", None)
        if unwrapped is not None and unwrapped is not env:
            task = getattr(unwrapped, "task", None)
            if isinstance(task, DrivingTask):
                return task
        env = getattr(env, "venv", None) or getattr(env, "env", None)
        seen += 1
    return None


# -- files -----------------------------------------------------------------------------------


def add_layout_to_zip(path: str | os.PathLike[str], layout: TaskLayout) -> None:
    """Append the layout member to the SB3 ``.zip`` at ``path`` (replacing none: the file was
    just written by ``model.save``)."""
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        if LAYOUT_MEMBER in archive.namelist():
            raise ConfigError(f"{path}: already holds {LAYOUT_MEMBER}")
        archive.writestr(LAYOUT_MEMBER, json.dumps(layout.to_dict(), indent=2))


def read_layout(path: str | os.PathLike[str]) -> TaskLayout | None:
    """The layout saved with the model at ``path`` (an SB3 ``.zip`` or a BC ``.pt``), or None
    for a model written before layouts were saved. :class:`ConfigError` for an unreadable one."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such model file")
    if zipfile.is_zipfile(path) and path.suffix != ".pt":
        with zipfile.ZipFile(path) as archive:
            if LAYOUT_MEMBER not in archive.namelist():
                return None
            try:
                data = json.loads(archive.read(LAYOUT_MEMBER))
            except (ValueError, UnicodeDecodeError) as exc:
                raise ConfigError(f"{path}: {LAYOUT_MEMBER} is not JSON ({exc})") from None
        return TaskLayout.from_dict(data, f"{path}: {LAYOUT_MEMBER}")
    from .baselines.bc import read_bc_layout

    data = read_bc_layout(path)
    return None if data is None else TaskLayout.from_dict(data, f"{path}: 'layout'")


@dataclass(frozen=True)
class SavedPolicy:
    """A model read from a file with the task layout it was trained on.

    ``predict`` is the model's; :func:`emdp_drive.evaluation.runner.evaluate` builds the task from
    ``task_layout`` (its ``action``, ``observation``, ... keywords, when given, must agree).

    Attributes:
        model: the SB3 model or :class:`~emdp_drive.baselines.bc.BehaviourCloning`.
        task_layout: the layout saved with it, or None (an older file: defaults apply).
        path: the file.
    """

    model: Any
    task_layout: TaskLayout | None
    path: Path

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def observation_space(self) -> Any:
        return getattr(self.model, "observation_space", None)

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> Any:
        return self.model.predict(observation, *args, **kwargs)


SB3_ALGORITHMS = ("ppo", "a2c", "sac", "td3", "dqn")


def load_policy(path: str | os.PathLike[str], algo: str | None = None) -> SavedPolicy:
    """Read a model and its layout: an SB3 ``.zip`` (class ``algo``, default ``"ppo"``) or a
    BC ``.pt``.

    Warns (:class:`UserWarning`, one line) when ``algo`` is given for a ``.pt`` (a BC policy
    has no SB3 class: it is ignored) and when the file holds no task layout (a plain SB3
    ``model.save``: it is scored in the default task, which may not be the one it was trained
    in). Raises :class:`ConfigError` naming the file for a missing, unreadable or foreign file.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such model file")
    if path.suffix == ".pt":
        from .baselines.bc import BehaviourCloning

        if algo is not None:
            warnings.warn(
                f"{path}: algo {algo!r} ignored: a .pt is a BC policy, not an SB3 model",
                UserWarning,
                stacklevel=2,
            )
        model: Any = BehaviourCloning.load(path)
    elif path.suffix == ".zip":
        algo = "ppo" if algo is None else algo
        if algo.lower() not in SB3_ALGORITHMS:
            raise ConfigError(f"algo {algo!r}: use one of {', '.join(SB3_ALGORITHMS)}")
        try:
            import stable_baselines3 as sb3
        except ImportError:
            raise ConfigError(
                f"{path}: an SB3 model needs stable-baselines3 (pip install 'emdp_drive[train]')"
            ) from None
        try:
            model = getattr(sb3, algo.upper()).load(str(path), device="cpu")
        except Exception as exc:  # SB3 raises many kinds; name the file and the algorithm
            raise ConfigError(
                f"{path}: could not load it as {algo.upper()} ({type(exc).__name__}: {exc}); "
                "check the algorithm"
            ) from None
    else:
        raise ConfigError(f"{path}: expected an SB3 model (.zip) or a BC policy (.pt)")
    layout = read_layout(path)
    if layout is None:
        warnings.warn(
            f"{path}: no task layout saved with this model (save it with "
            "emdp_drive.baselines.training.save_model); scoring it in the default task "
            "(observation, kernel, action set)",
            UserWarning,
            stacklevel=2,
        )
    if layout is not None and layout.policy is not None:
        from .baselines.recipe import SavedRecipePolicy

        model = SavedRecipePolicy(model, layout, where=str(path))
    return SavedPolicy(model, layout, path)
