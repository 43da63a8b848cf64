"""The task layout a model was trained on, saved with the model and read back to evaluate it.

A policy only means something in the eMDP it was trained in: the observation vector it reads
(:class:`~emdp_drive.observation.ObservationConfig`), what its actions mean (the ego kernel and
its parameters, continuous or discrete, the meta-actions), how long an action is held
(``steps_per_action``) and what it was rewarded for (reward and termination terms).
:class:`TaskLayout` holds these; :func:`~emdp_drive.baselines.training.save_model` and
:meth:`~emdp_drive.baselines.bc.BehaviourCloning.save` write it into every model file, and
:func:`load_policy` (used by ``emdp-drive eval``, ``examples/evaluate.py`` and the pytest
plugin's ``emdp_policy`` fixture) reads it back so the model is scored in its own task.

Persistence sits below what it persists: this module imports nothing of the trainers. Kernels,
terms and features are stored as the name their class is registered under in
:mod:`emdp_drive.registry` plus their parameters; model files other than SB3's ``.zip`` are read
by the registered model formats (``.pt``: behaviour cloning's) and a saved ``policy`` is wrapped
by the registered policy kind (``residual`` / ``plain``: the training recipe's), all registered
by :mod:`emdp_drive.baselines` and found through the registry.

File format (version ``emdp_drive.TaskLayout/2``; ``/1`` files are read too), one JSON object:

- in an SB3 ``.zip``: the member ``emdp_drive_layout.json`` (SB3's ``load`` ignores it);
- in a BC ``.pt``: the ``"layout"`` entry of the saved dict.

Keys: ``format``; ``observation`` (every ``ObservationConfig`` field, ``lane_features``
resolved to true/false); ``observation_size`` (F); ``kernel`` (``{"name": registered kernel,
"params": its parameters}``, see :mod:`emdp_drive.registry`; a field ``dt`` is replaced by the
evaluated log's; in ``/1`` files every ``BicycleParams`` field, the kinematic bicycle);
``action`` (``"continuous"`` / ``"discrete"``); ``meta_actions`` (``[M, 2]`` list or null);
``steps_per_action``; ``reward_terms`` and ``terminations`` (lists of ``{"name", "repr"}``,
with ``"kind"`` (the registered name) and ``"params"`` for a registered term, which
:meth:`TaskLayout.build_terms` rebuilds); ``penalize_termination``;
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

import dataclasses
import json
import os
import warnings
import zipfile
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .ego_kernel import BicycleParams
from .errors import ConfigError
from .features import feature_from_spec, feature_spec
from .observation import ObservationConfig
from .registry import KERNELS, MODELS, POLICIES, TERMS, from_parameters, parameters

if TYPE_CHECKING:
    from .envs.config import TaskConfig

__all__ = [
    "LAYOUT_FORMAT",
    "LAYOUT_MEMBER",
    "SavedPolicy",
    "TaskLayout",
    "build_kernel",
    "find_task",
    "kernel_name_for",
    "kernel_parameters",
    "load_policy",
    "read_layout",
]

LAYOUT_FORMAT = "emdp_drive.TaskLayout/2"
"""The ``format`` value of a layout written by this version."""

READ_FORMATS = ("emdp_drive.TaskLayout/1", LAYOUT_FORMAT)
"""The ``format`` values this version reads (``/1``: the kernel is the kinematic bicycle)."""

LAYOUT_MEMBER = "emdp_drive_layout.json"
"""The member of an SB3 ``.zip`` that holds the layout."""


@dataclass(frozen=True, slots=True)
class TaskLayout:
    """What a model needs of its eMDP to act as it was trained to.

    Attributes:
        observation: the observation layout (``lane_features`` resolved).
        observation_size: F, the length of the observation vector.
        kernel: the ego kernel's parameters (action scaling and limits): the instance of the
            parameters dataclass its class is registered with (``BicycleParams``,
            ``UnicycleParams``), the kernel itself for a dataclass kernel, None for one without
            parameters; a ``dt`` field is the training log's and is replaced by each evaluated
            log's.
        action: ``"continuous"`` or ``"discrete"``.
        meta_actions: ``[M, 2]`` normalised actions of the discrete set, or None (continuous).
        steps_per_action: log steps one action is held.
        reward_terms: ``{"name", "repr"}`` of each reward term, with ``kind`` and ``params``
            for a registered one (:meth:`build_terms`).
        terminations: the same of each termination term.
        penalize_termination: the rule that charged terminated episodes their skipped steps
            (``"held"`` / ``"last"``; ``True`` in layouts saved before the rules had names),
            or False.
        features: records of the task's observation features (after the built-in groups).
        policy: how the saved network acts (None: on the whole observation), see the module.
        kernel_name: the name the kernel's class is registered under (:mod:`emdp_drive.registry`);
            None: the one registered with ``kernel``'s parameters class.
    """

    observation: ObservationConfig
    observation_size: int
    kernel: BicycleParams
    action: str = "continuous"
    meta_actions: tuple[tuple[float, float], ...] | None = None
    steps_per_action: int = 1
    reward_terms: tuple[dict[str, str], ...] = ()
    terminations: tuple[dict[str, str], ...] = ()
    penalize_termination: bool | str = True
    features: tuple[dict[str, Any], ...] = ()
    policy: dict[str, Any] | None = None
    kernel_name: str | None = None

    def __post_init__(self) -> None:
        if self.kernel_name is None:
            object.__setattr__(self, "kernel_name", kernel_name_for(self.kernel))

    @classmethod
    def from_task(cls, task: Any) -> TaskLayout:
        """The layout of a :class:`~emdp_drive.envs.task.DrivingTask`; :class:`ConfigError` when
        its kernel's class is not registered (a saved model could not rebuild it)."""
        sim = task.sim
        discrete = task.action_kind == "discrete"
        kernel_name, kernel = kernel_parameters(task.kernel)
        return cls(
            kernel_name=kernel_name,
            observation=task.observation_config,
            observation_size=int(task.observation_size),
            kernel=kernel,
            action=task.action_kind,
            meta_actions=(
                tuple((float(a), float(s)) for a, s in task.meta_actions) if discrete else None
            ),
            steps_per_action=int(task.steps_per_action),
            reward_terms=tuple(_term(t) for t in sim.reward_terms),
            terminations=tuple(_term(t) for t in sim.termination_terms),
            penalize_termination=sim.penalty or False,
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
            "kernel": {
                "name": self.kernel_name,
                "params": parameters(self.kernel, f"kernel {self.kernel_name}"),
            },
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
        if not isinstance(data, dict) or data.get("format") not in READ_FORMATS:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ConfigError(
                f"{where}: field 'format' is {found!r}, expected {LAYOUT_FORMAT!r}; the model "
                "was written by another emdp_drive version, retrain or re-save it"
            )
        try:
            observation = ObservationConfig(**_known(ObservationConfig, data["observation"]))
            if data["format"] == READ_FORMATS[0]:  # /1: every field of the kernel's parameters
                kernel_name, kernel = _read_v1_kernel(data["kernel"], f"{where}: field 'kernel'")
            else:
                kernel_name, kernel = _read_kernel(data["kernel"], f"{where}: field 'kernel'")
            meta = data.get("meta_actions")
            return cls(
                kernel_name=kernel_name,
                observation=observation,
                observation_size=int(data["observation_size"]),
                kernel=kernel,
                action=str(data["action"]),
                meta_actions=None if meta is None else tuple((float(a), float(s)) for a, s in meta),
                steps_per_action=int(data["steps_per_action"]),
                reward_terms=tuple(dict(t) for t in data.get("reward_terms", ())),
                terminations=tuple(dict(t) for t in data.get("terminations", ())),
                penalize_termination=_penalty_record(data.get("penalize_termination", True)),
                features=tuple(dict(f) for f in data.get("features") or ()),
                policy=None if data.get("policy") is None else dict(data["policy"]),
            )
        except ConfigError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(
                f"{where}: malformed task layout ({type(exc).__name__}: {exc})"
            ) from None

    def build_features(self, where: str = "layout") -> tuple[Any, ...]:
        """The observation features the model was trained with, rebuilt (built-in and registered
        ones; :class:`ConfigError` naming a feature whose class is not registered)."""
        return tuple(feature_from_spec(spec, where) for spec in self.features)

    def build_terms(self, which: str = "reward", where: str = "layout") -> tuple[Any, ...]:
        """The reward (``which="reward"``) or termination (``"termination"``) terms the model was
        trained with, rebuilt from their registered names and parameters; :class:`ConfigError`
        naming a term whose class is not registered (or a layout saved before terms were)."""
        if which not in ("reward", "termination"):
            raise ConfigError(
                f"build_terms: 'which' must be 'reward' or 'termination', got {which!r}"
            )
        records = self.reward_terms if which == "reward" else self.terminations
        out = []
        for record in records:
            kind = record.get("kind")
            if not isinstance(kind, str):
                raise ConfigError(
                    f"{where}: the {which} term {record.get('name')!r} ({record.get('repr')}) was "
                    "saved without a registered class; register it with emdp_drive.register_term "
                    "before saving, or pass the terms yourself"
                )
            cls = TERMS.get(kind, where)
            out.append(from_parameters(cls, record.get("params") or {}, f"{where}: term {kind}"))
        return tuple(out)

    def make_kernel(self, dt: float | None = None) -> Any:
        """The ego kernel the model was trained with (with step ``dt`` [s] when given: the
        evaluated log's), rebuilt from its registered name and parameters."""
        assert self.kernel_name is not None
        return build_kernel(self.kernel_name, self.kernel, dt)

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
            "kernel_name": self.kernel_name,
            "meta_actions": None if self.meta_actions is None else np.asarray(self.meta_actions),
        }

    def task_config(self, dt: float | None = None, *, terms: bool = False) -> TaskConfig:
        """The :class:`~emdp_drive.envs.config.TaskConfig` of the task the model acts in: its
        observation, kernel (with step ``dt`` [s] when given: the evaluated log's), action,
        meta-actions, steps per action and features; with ``terms=True`` also the reward and
        termination terms it was trained with (rebuilt by :meth:`build_terms`: registered
        terms only) and ``penalize_termination``. Egos, windows, seeds and the backend are the
        caller's: ``layout.task_config(log.dt).replace(ego="moving")``."""
        from .envs.config import TaskConfig  # lazy: the envs package imports gymnasium

        config = TaskConfig(
            observation=self.observation,
            kernel=self.make_kernel(dt),
            action=self.action,
            meta_actions=self.meta_actions,
            steps_per_action=self.steps_per_action,
            features=self.build_features(),
        )
        if terms:
            config = replace(
                config,
                reward_terms=self.build_terms("reward"),
                terminations=self.build_terms("termination"),
                penalize_termination=self.penalize_termination,
            )
        return config

    def env_kwargs(self, dt: float | None = None) -> dict[str, Any]:
        """Keywords of :class:`~emdp_drive.envs.gym_env.EgoReplayEnv` / ``DrivingTask`` for this
        layout: the fields of :meth:`task_config` that differ from the defaults (the kernel with
        ``dt`` when given: the log's step)."""
        return self.task_config(dt).non_default()

    def describe(self) -> str:
        """One line for messages: action, kernel and its action scale, observation size and
        groups."""
        lanes = "on" if self.observation.lane_features else "off"
        try:
            first, second = self.make_kernel().action_scale
            scale = f" (action ±1 = {first:.3g}, {second:.3g})"
        except Exception:  # a message must not fail on a kernel that cannot be rebuilt here
            scale = ""
        return (
            f"{self.action} actions, kernel {self.kernel_name}{scale}, {self.steps_per_action} "
            f"step(s) per action, {self.observation_size} observation features (lane features "
            f"{lanes})"
        )


def _term(term: Any) -> dict[str, Any]:
    """A term's record: name and repr; its registered name and parameters when it has them."""
    record: dict[str, Any] = {
        "name": str(getattr(term, "name", type(term).__name__)),
        "repr": repr(term),
    }
    kind = TERMS.name_of(type(term))
    if kind is not None:
        record["kind"] = kind
        record["params"] = parameters(term, f"term {kind}")
    return record


def kernel_parameters(kernel: Any) -> tuple[str, Any]:
    """(the name ``kernel``'s exact class is registered under, its parameters as
    :attr:`TaskLayout.kernel` holds them); :class:`ConfigError` naming the fix for a kernel whose
    class is not registered (a subclass of a registered kernel included)."""
    cls = type(kernel)
    name = KERNELS.name_of(cls)
    if name is None:
        raise ConfigError(
            f"the task's kernel {cls.__name__} is not registered, so a saved model could not "
            f"rebuild it; register its class: emdp_drive.register_kernel({cls.__name__!r}, "
            f"{cls.__name__}) (a dataclass, or params=<the dataclass its __init__ takes>), or "
            "save the network alone with model.save"
        )
    params_type = KERNELS.options(name)["params"]
    if params_type is None:
        return name, (kernel if dataclasses.is_dataclass(kernel) else None)
    params = getattr(kernel, "params", None)
    if type(params) is not params_type:
        raise ConfigError(
            f"kernel {name}: its 'params' is {type(params).__name__}, but the class is registered "
            f"with params={params_type.__name__}; keep the parameters in kernel.params"
        )
    return name, params


def build_kernel(name: str, params: Any, dt: float | None = None) -> Any:
    """The kernel registered as ``name`` built from ``params`` (see :attr:`TaskLayout.kernel`),
    with its ``dt`` field set to ``dt`` [s] when given."""
    cls = KERNELS.get(name)
    if dt is not None and dataclasses.is_dataclass(params) and "dt" in _field_names(params):
        params = replace(params, dt=float(dt))
    if KERNELS.options(name)["params"] is not None:
        return cls(params)
    if params is None:
        return cls()
    return replace(params)  # a dataclass kernel is its own parameters: a copy


def _field_names(value: Any) -> set[str]:
    return {f.name for f in fields(value) if f.init}


def _read_kernel(record: Any, where: str) -> tuple[str, Any]:
    """(name, parameters) of a ``/2`` kernel record."""
    if not isinstance(record, dict) or not isinstance(record.get("name"), str):
        raise ConfigError(f"{where}: {record!r} is not a {{'name', 'params'}} kernel record")
    name = record["name"]
    cls = KERNELS.get(name, where)
    params_type = KERNELS.options(name)["params"]
    values = record.get("params") or {}
    if params_type is not None:
        return name, from_parameters(params_type, values, where)
    if dataclasses.is_dataclass(cls):
        return name, from_parameters(cls, values, where)
    return name, None


def _read_v1_kernel(values: Any, where: str) -> tuple[str, Any]:
    """(name, parameters) of a ``/1`` kernel record: the fields of ``BicycleParams`` (the only
    kernel then), or of the one registered kernel whose parameters have exactly these fields (a
    ``Unicycle``'s, which ``/1`` files stored but could not read back)."""
    keys = set(values) if isinstance(values, dict) else set()
    if not keys <= {f.name for f in fields(BicycleParams)}:
        for name in KERNELS.names():
            params_type = KERNELS.options(name)["params"]
            if params_type is not None and keys == {f.name for f in fields(params_type)}:
                return name, from_parameters(params_type, values, where)
    return "KinematicBicycle", from_parameters(BicycleParams, values, where)


def kernel_name_for(params: Any) -> str:
    """The name of the registered kernel whose parameters ``params`` are (the built-in one when
    one is; a layout built without ``kernel_name``); :class:`ConfigError` when none or several."""

    def owners(names: list[str]) -> list[str]:
        return [
            name
            for name in names
            if KERNELS.options(name)["params"] is type(params)
            or (KERNELS.options(name)["params"] is None and KERNELS.get(name) is type(params))
        ]

    builtin = owners(KERNELS.names(builtin=True))  # first, without importing any extension
    if len(builtin) == 1:
        return builtin[0]
    matches = owners(KERNELS.names())
    if len(matches) == 1:
        return matches[0]
    raise ConfigError(
        f"TaskLayout: kernel parameters {type(params).__name__} belong to "
        f"{', '.join(matches) or 'no registered kernel'}; pass kernel_name="
    )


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
    if path.suffix != ".zip" and path.suffix in MODELS:
        data = MODELS.get(path.suffix).read_layout(path)
        return None if data is None else TaskLayout.from_dict(data, f"{path}: 'layout'")
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            if LAYOUT_MEMBER not in archive.namelist():
                return None
            try:
                data = json.loads(archive.read(LAYOUT_MEMBER))
            except (ValueError, UnicodeDecodeError) as exc:
                raise ConfigError(f"{path}: {LAYOUT_MEMBER} is not JSON ({exc})") from None
        return TaskLayout.from_dict(data, f"{path}: {LAYOUT_MEMBER}")
    raise ConfigError(f"{path}: {_model_kinds()}")


def _model_kinds() -> str:
    return "expected an SB3 model (.zip) or " + " / ".join(
        f"a {MODELS.get(suffix).description} ({suffix})" for suffix in MODELS.names()
    )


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
    file of a registered model format (a BC ``.pt``, :func:`~emdp_drive.registry.register_model_format`).
    A layout's ``policy`` is wrapped by its registered kind
    (:func:`~emdp_drive.registry.register_policy`).

    Warns (:class:`UserWarning`, one line) when ``algo`` is given for a ``.pt`` (a BC policy
    has no SB3 class: it is ignored) and when the file holds no task layout (a plain SB3
    ``model.save``: it is scored in the default task, which may not be the one it was trained
    in). Raises :class:`ConfigError` naming the file for a missing, unreadable or foreign file.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such model file")
    if path.suffix != ".zip" and path.suffix in MODELS:
        loader = MODELS.get(path.suffix)
        if algo is not None:
            warnings.warn(
                f"{path}: algo {algo!r} ignored: a {path.suffix} is a {loader.description}, not "
                "an SB3 model",
                UserWarning,
                stacklevel=2,
            )
        model: Any = loader.load(path)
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
        raise ConfigError(f"{path}: {_model_kinds()}")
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
        kind = layout.policy.get("kind")
        if not isinstance(kind, str):
            raise ConfigError(
                f"{path}: field 'policy' is {layout.policy!r}; expected a 'kind' (re-save the "
                "model)"
            )
        model = POLICIES.get(kind, f"{path}: field 'policy.kind'")(model, layout, where=str(path))
    return SavedPolicy(model, layout, path)


def _penalty_record(value: Any) -> bool | str:
    """A stored ``penalize_termination``: a rule name kept as it is, anything else as a bool."""
    return value if isinstance(value, str) else bool(value)
