"""The driving training recipe: PPO in the eMDP that starts at a reference and keeps only what
a validation log confirms.

What the measurements behind it showed (``docs/training.md``, ``docs/results/driving/``):

* a Gaussian PPO policy started anywhere but at a good controller spends most of its return
  on its own exploration noise, and the updates move its *mean* away from the start: on every
  shipped SUMO family the deterministic policy got worse than where it started, on the
  training logs as well as on held-out ones;
* IDM with lane keeping (:class:`~emdp_drive.baselines.reference.IDMPolicy`) is the strongest
  policy we have on held-out logs (below constant velocity and BC everywhere).

So the recipe trains PPO as a residual on IDM with its output layer zeroed (it starts exactly
at IDM), scores checkpoints closed loop on held-out *validation* logs (never the test logs)
and returns the best one next to the last one. :func:`choose_reference` picks the start
among several references by the same validation logs (the comparison offers IDM and BC: BC
wins in stop-and-go traffic, where IDM's "hold" never restarts). With ``residual=False`` it
is plain PPO that starts at constant velocity (zero mean), optionally from a BC actor
(``init_from``). :meth:`TrainedDriving.save` writes a model that ``emdp-drive eval`` and
``evaluate`` rebuild (:class:`SavedRecipePolicy`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..features import EgoHistory, feature_spec
from ..layout import TaskLayout, add_layout_to_zip
from . import evaluation as ev
from . import training as tr
from ._policy import Predictor
from .reference import ConstantVelocityPolicy, IDMPolicy
from .residual import ResidualPolicy, _check_scale

__all__ = [
    "DrivingRecipe",
    "FromFactory",
    "IDMReference",
    "SavedRecipePolicy",
    "TrainedDriving",
    "ValidationScorer",
    "choose_reference",
    "idm_references",
    "recipe_layout",
    "train_driving_ppo",
]


@dataclass(frozen=True)
class DrivingRecipe:
    """Settings of :func:`train_driving_ppo` (the defaults are the ones measured).

    The defaults (issue 13, ``docs/training.md``): PPO is a *linear* residual on IDM's
    acceleration (steering stays IDM's), whose only inputs are the ego's own mean
    acceleration and yaw rate over the last 0.5, 1 and 2 s (the logged expert's past at a
    takeover), with no output bias (zero input, zero residual), exploration log std
    (-3.5, -5.5), twin envs with common random numbers. For plain PPO on the whole
    observation use ``DrivingRecipe(residual=False, features=None, history=None,
    net_arch=(64, 64), action_bias=True, log_std=-2.5, twins=False)``.

    Attributes:
        steps: PPO timesteps.
        num_envs: parallel envs (one batched task).
        window: training episodes are windows of this many steps (uniform starts).
        gamma: discount (the end value when annealing).
        anneal_gamma: anneal γ from 0 to ``gamma`` over the first 80 % of training (Sec. 4).
        learning_rate: Adam step size.
        log_std: initial log standard deviation of the actions (normalised units).
        checkpoints: validation evaluations along training (the start is scored too).
        residual: act as a residual on IDM (True) or alone from zero mean = constant velocity.
        eval_window: validation episodes: this many steps from every ``eval_window``-th step.
        repeat: log steps per PPO decision (the reference still acts at every step).
        history: lags [s] of the ego's own mean acceleration and yaw rate appended to the
            observation (:mod:`~emdp_drive.baselines.history`), or None.
        use_sde: gSDE exploration (time-correlated noise), resampled every ``sde_sample_freq``
            decisions.
        sde_sample_freq: see ``use_sde`` (-1: once per rollout).
        n_steps: rollout length per env (default ``max(4096 // num_envs, 16)``).
        n_epochs: PPO epochs per rollout.
        batch_size: PPO minibatch size (default ``min(1024, n_steps * num_envs)``).
        scale: the residual's scale (normalised action units), or one per component:
            ``(1, 0)`` leaves steering to the reference.
        lr_decay: the learning rate falls linearly from ``learning_rate`` to ``learning_rate *
            lr_decay`` over ``steps`` (1: constant). PPO's mean wanders with its gradient noise
            at a spread set by the step size; a falling rate lets it settle.
        action_bias: learn the bias of the actor's output layer; False keeps it at 0, so the
            residual is 0 where the actor's inputs are (a constant offset of 0.015 costs
            ~0.8 m of ADE, and Adam moves a bias at its full step size whatever the signal).
        twins: common random numbers: env ``i + B/2`` always replays env ``i``'s episode
            and step, and each advantage is the λ-return minus the twin's
            (:class:`~emdp_drive.baselines.decisions.TwinAdvantages`).
        selection_z: a checkpoint replaces the start (the reference alone, step 0) only when
            its validation ADE is lower by more than ``selection_z`` standard errors of the
            per-episode differences from the start's (a paired test over the same validation
            episodes); among those, the lowest ADE is kept. 0: the lowest validation ADE,
            however small the margin. A few validation files give a few dozen episodes, whose
            noise a checkpoint can win by chance (:meth:`DrivingRecipe.real`).
    """

    steps: int = 200_000
    num_envs: int = 64
    window: int = 20
    gamma: float = 0.95
    anneal_gamma: bool = False
    learning_rate: float = 3e-4
    log_std: float | tuple[float, float] = (-3.5, -5.5)
    checkpoints: int = 5
    residual: bool = True
    eval_window: int = 100
    repeat: int = 1
    history: tuple[float, ...] | None = (0.5, 1.0, 2.0)
    use_sde: bool = False
    sde_sample_freq: int = -1
    n_steps: int | None = None
    n_epochs: int = 5
    batch_size: int | None = None
    scale: float | tuple[float, float] = (1.0, 0.0)
    twins: bool | str = True
    features: tuple[str, ...] | None = ()
    lr_decay: float = 1.0
    history_mode: str = "own"
    antithetic: bool = False
    horizon: float | None = None
    action_bias: bool = False
    net_arch: tuple[int, ...] = ()
    selection_z: float = 0.0

    def __post_init__(self) -> None:
        for name in ("steps", "num_envs", "window", "checkpoints", "eval_window", "repeat"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"DrivingRecipe: {name!r} must be an integer >= 1, got {value!r}")
        if not (isinstance(self.selection_z, int | float) and 0 <= self.selection_z < np.inf):
            raise ConfigError(
                f"DrivingRecipe: 'selection_z' must be a number >= 0, got {self.selection_z!r}"
            )
        if not 0 <= self.gamma <= 1:
            raise ConfigError(f"DrivingRecipe: 'gamma' must be in [0, 1], got {self.gamma}")
        if not self.learning_rate > 0:
            raise ConfigError(
                f"DrivingRecipe: 'learning_rate' must be > 0, got {self.learning_rate}"
            )
        log_std = np.atleast_1d(np.asarray(self.log_std, np.float64))
        if log_std.size not in (1, 2) or not np.all(np.isfinite(log_std)):
            raise ConfigError(
                f"DrivingRecipe: 'log_std' must be a number or (acceleration, steering), got "
                f"{self.log_std!r}"
            )
        if not 0 <= self.lr_decay <= 1:
            raise ConfigError(f"DrivingRecipe: 'lr_decay' must be in [0, 1], got {self.lr_decay}")
        if self.twins not in (False, True, "return", "advantage"):
            raise ConfigError(
                f"DrivingRecipe: 'twins' must be False, True, 'return' or 'advantage', got "
                f"{self.twins!r}"
            )
        if self.twins and self.num_envs % 2:
            raise ConfigError(
                f"DrivingRecipe: 'twins' needs an even 'num_envs', got {self.num_envs}"
            )
        if self.antithetic and not self.twins:
            raise ConfigError("DrivingRecipe: 'antithetic' noise needs 'twins'")
        if self.features is not None and len(self.features) == 0 and self.history is None:
            raise ConfigError(
                "DrivingRecipe: the actor would see nothing: 'features=()' needs 'history' "
                "(or features=None for the whole observation)"
            )
        if self.history_mode not in ("own", "start"):
            raise ConfigError(
                f"DrivingRecipe: 'history_mode' must be 'own' or 'start', got {self.history_mode!r}"
            )

    @classmethod
    def real(cls, steps: int = 200_000) -> DrivingRecipe:
        """The settings measured on real urban driving (24 WOMD scenarios, issue 27 part 3):
        a (64, 64) MLP residual over the whole observation and the ego history, on
        acceleration and (x 0.3) steering, no output bias, whole-presence training windows
        (91 steps, gamma 0.99), learning rate 1e-4. Put it on the IDM variant that
        :func:`choose_reference` picks from :func:`idm_references` (and BC) on the
        validation logs.

        What it gives (``split_files(files, (16, 4, 4), seed=0)``, ``ego="moving"``, kernel
        lf = lr = half the median length, max_steer 0.6 rad; whole-presence windows; held-out
        ADE [m] / collision rate over the 11 held-out episodes; validation picks IDM
        ``"leader"``): PPO seeds 0 / 1 / 2: 8.70 / 8.60 / 8.58, all 0.18, against IDM
        (``"hold"``) 9.15 / 0.27, constant velocity 8.88 / 0.27, BC 9.10-9.48 / 0.27-0.36. But
        IDM ``"leader"`` alone gets 8.40 / 0.18: what beats the baselines is the validation's
        choice of reference, and PPO gives back part of it. With split seed 1 (28 held-out
        episodes) validation again picks ``"leader"``, PPO gets 4.91 / 5.46 / 4.91 (two seeds
        select step 0) against IDM 4.84, constant velocity 7.36, BC 8.07-8.19, collisions
        equal to IDM's (0.14). No PPO variant measured improved held-out ADE over its start,
        although validation ADE fell by up to 12 %. A 6-fold cross-validation by file (every
        file held out once, 239 episodes, 3 seeds) pools to 4.88 / 4.74 / 4.85 m against IDM
        ``"leader"`` 4.73, IDM 5.66, constant velocity 7.37, BC 7.60, and PPO does not lower
        the closed-loop ADE on its own training logs either. About 15-27 s of training on 16
        logs. Hence ``selection_z=2``: a checkpoint must beat the reference by 2 standard errors
        on validation; in the 6-fold run (``docs/results/real/``) none did, so PPO keeps its
        reference, and on the 16 / 4 / 4 splits of ``docs/results/real-cli/`` it lifted PPO from
        below IDM in 1 of 3 seeds to 2 of 3.
        """
        return cls(
            steps=steps,
            window=91,
            gamma=0.99,
            learning_rate=1e-4,
            features=None,
            net_arch=(64, 64),
            scale=(1.0, 0.3),
            selection_z=2.0,
        )

    @property
    def rollout_steps(self) -> int:
        """PPO's ``n_steps`` (per env, per rollout): ``n_steps``, else 4,096 / ``num_envs``
        (at least 16)."""
        return self.n_steps or max(4096 // self.num_envs, 16)

    @property
    def chunk(self) -> int:
        """Timesteps asked of each ``learn`` call between checkpoints."""
        return max(self.steps // self.checkpoints, 1)

    @property
    def timesteps_trained(self) -> int:
        """The timesteps :func:`train_driving_ppo` really trains (:func:`planned_timesteps`
        of :attr:`chunk` and rollouts of ``rollout_steps * num_envs``): 40,960 for the
        default 40,000 in 5 chunks on 16 envs."""
        return planned_timesteps(self.steps, self.chunk, self.rollout_steps * self.num_envs)

    @property
    def stateless(self) -> bool:
        """The agent acts on the current observation alone (no history, repeat or subset)."""
        return (
            self.repeat == 1
            and self.history is None
            and self.features is None
            and self.horizon is None
        )

    def policy(self, learner: Any, reference: Callable[[Any], Any] | None = IDMPolicy) -> Any:
        """The policy that acts like the trained agent: ``learner`` (a PPO model, e.g.
        ``PPO.load(path)``) with this recipe's reference, residual scale, decision rate,
        history and observation subset. Stateless recipes give a
        :class:`~emdp_drive.baselines.residual.ResidualPolicy` (or the learner itself without a
        reference); the others a :class:`~emdp_drive.baselines.decisions.DecisionPolicy`, which
        ``run_episodes`` / ``run_episodes_batched`` bind to the task they evaluate."""
        from .decisions import DecisionPolicy, _settings

        if self.stateless and reference is None:
            return learner
        if self.stateless:
            return _BoundResidual(learner, reference, self.scale)
        return DecisionPolicy(learner, reference=reference, **_settings(self))


class _BoundResidual:
    """``ResidualPolicy(learner, reference(task), scale)`` once bound to a task (``for_task``)."""

    def __init__(self, learner: Any, reference: Callable[[Any], Any], scale: Any) -> None:
        self.learner, self.reference, self.scale = learner, reference, scale

    def for_task(self, task: Any) -> ResidualPolicy:
        return ResidualPolicy(self.learner, self.reference(task), self.scale)

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        raise ConfigError(
            "this residual policy is bound by run_episodes / run_episodes_batched; call "
            "for_task(task) first to use it directly"
        )


class ValidationScorer:
    """Closed-loop metrics of policies on a fixed set of logs: episodes of ``window`` steps
    from every ``window``-th step of every ego's presence, all stepped at once
    (:func:`~emdp_drive.baselines.evaluation.run_episodes_batched`)."""

    def __init__(
        self, logs: Any, ego: Any, task_kwargs: dict[str, Any] | None = None, window: int = 100
    ) -> None:
        from ..envs.task import DrivingTask

        kwargs = {"terminations": (), **(task_kwargs or {})}
        probe = DrivingTask(logs, ego=ego, num_slots=1, **kwargs)
        self.pins = [
            (e, s)
            for e, length in enumerate(probe.demos.lengths)
            for s in range(0, int(length) - 1, window)
        ]
        self.window = int(window)
        self.task = DrivingTask(logs, ego=ego, num_slots=len(self.pins), **kwargs)

    def __call__(self, policy: Any) -> dict[str, float]:
        return self.scored(policy)[0]

    def scored(self, policy: Any) -> tuple[dict[str, float], np.ndarray]:
        """(the summary of :meth:`__call__`, ``[E]`` each episode's share of the summary's
        ADE: its ADE [m] times its steps over the mean steps, so the shares' mean is the ADE)."""
        results = ev.run_episodes_batched(policy, self.task, self.pins, max_steps=self.window)
        steps = np.array([r.length for r in results], np.float64)
        shares = np.array([r.ade for r in results], np.float64) * steps / max(steps.mean(), 1e-12)
        return ev.summarise(results), shares

    def agreement(self, policy: Any, tolerance: float = 0.1) -> float:
        """The share of the expert's states (those the episodes cover) on which ``policy``
        takes the expert's action (:func:`~emdp_drive.baselines.evaluation.
        agreement_on_expert_states`)."""
        return ev.agreement_on_expert_states(
            policy, self.task, self.pins, max_steps=self.window, tolerance=tolerance
        )


REFERENCE_MEMBER = "emdp_drive_reference.pt"
"""The member of a saved recipe ``.zip`` holding a BC reference's network."""


class FromFactory:
    """``factory(task)`` (e.g. an :class:`IDMReference`) as a policy that
    :class:`ValidationScorer` and :func:`~emdp_drive.evaluation.evaluate` bind to each task
    they run (``for_task``)."""

    def __init__(self, factory: Callable[[Any], Any]) -> None:
        self.factory = factory

    def for_task(self, task: Any) -> Any:
        return self.factory(task)

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        raise ConfigError("FromFactory: bind it to a task first (for_task)")


@dataclass(frozen=True)
class IDMReference:
    """``task -> IDMPolicy(task, desired_speed=...)``: an IDM variant as the residual's
    reference, which a saved recipe model rebuilds from its layout (``reference_options``)."""

    desired_speed: str | float = "hold"

    def __call__(self, task: Any) -> IDMPolicy:
        return IDMPolicy(task, desired_speed=self.desired_speed)


def idm_references() -> dict[str, Callable[[Any], Any]]:
    """``{"idm": IDM holding its speed (the default), "idm-leader": ... and following a faster
    leader, "idm-limit": textbook IDM towards the lane's speed limit}`` as ``task -> policy``
    factories, the candidates :func:`choose_reference` compares on real logs (add ``"bc"``)."""
    return {
        "idm": IDMReference("hold"),
        "idm-leader": IDMReference("leader"),
        "idm-limit": IDMReference("limit"),
    }


def choose_reference(
    validation: ValidationScorer, candidates: dict[str, Callable[[Any], Any]]
) -> tuple[str, Callable[[Any], Any], dict[str, float]]:
    """The reference the residual should start from: of ``candidates`` (name -> ``task ->
    policy``, e.g. ``{"idm": IDMPolicy, "bc": lambda task: bc}``) the one with the lowest ADE
    on the validation logs. Returns (its name, its factory, every candidate's validation ADE
    [m]). The held-out logs play no part."""
    if not candidates:
        raise ConfigError("choose_reference: give at least one candidate reference")
    scores = {name: validation(FromFactory(f))["ade"] for name, f in candidates.items()}
    best = min(scores, key=lambda name: scores[name])
    return best, candidates[best], scores


@dataclass
class TrainedDriving:
    """What :func:`train_driving_ppo` returns.

    Attributes:
        policy: the checkpoint with the lowest validation ADE (step 0 = the starting policy).
        last: the policy after the last update.
        model: the SB3 PPO model (holding the selected weights).
        reference: the policy the residual is added to (None without ``residual``).
        curve: ``(timesteps, validation ADE [m])`` at every checkpoint, the start first.
        selected_step: timesteps of the selected checkpoint.
        seconds: wall time of training and validation.
        layout: the task layout :meth:`save` writes with the model (the training task's, with
            the ego history as an observation feature and how the network acts), or None
            with ``layout_problem`` saying why this recipe cannot be saved that way.
    """

    policy: Any
    last: Any
    model: Any
    reference: Any
    curve: list[tuple[int, float]] = field(default_factory=list)
    selected_step: int = 0
    seconds: float = 0.0
    layout: Any = None
    layout_problem: str = ""

    def save(self, path: Any) -> Any:
        """Write the selected checkpoint to ``path`` (``.zip``) with a task layout that
        rebuilds its observation (``EgoHistory`` among the features) and its residual on IDM,
        so ``emdp-drive eval --policy path.zip`` and ``evaluate(load_policy(path), ...)`` act
        as :attr:`policy` does. Returns the path written."""
        if self.layout is None:
            raise ConfigError(f"TrainedDriving.save: {self.layout_problem}")
        if (self.layout.policy or {}).get("reference") != "bc":
            return tr.save_model(self.model, path, layout=self.layout)
        import tempfile
        import zipfile
        from pathlib import Path

        from .._atomic import atomic_write

        path = Path(path)
        path = path if path.suffix == ".zip" else path.with_suffix(path.suffix + ".zip")

        def write(tmp: Path) -> None:
            self.model.save(str(tmp))
            add_layout_to_zip(tmp, self.layout)
            with tempfile.TemporaryDirectory() as folder:
                network = self.reference.save(Path(folder) / "reference.pt")
                with zipfile.ZipFile(tmp, "a", compression=zipfile.ZIP_DEFLATED) as archive:
                    archive.write(network, REFERENCE_MEMBER)

        return atomic_write(path, write, suffix=".tmp.zip")


def recipe_layout(
    task: Any, recipe: DrivingRecipe, custom_reference: bool, reference: Any = None
) -> tuple[Any, str]:
    """(the :class:`~emdp_drive.layout.TaskLayout` of a model trained by ``recipe`` on
    ``task``, "") or (None, why it cannot describe it). The layout's observation is the
    task's plus :class:`~emdp_drive.features.EgoHistory` (``recipe.history``); its ``policy``
    names the network's input columns and the residual's reference: IDM, or a
    :class:`~emdp_drive.baselines.bc.BehaviourCloning` ``reference`` (custom_reference with a
    BC policy; :meth:`TrainedDriving.save` stores its network in the model file)."""
    from dataclasses import replace

    from .bc import BehaviourCloning

    on_bc = custom_reference and isinstance(reference, BehaviourCloning)
    if on_bc:
        custom_reference = False
    problems = [
        text
        for bad, text in (
            (recipe.repeat != 1, "repeat > 1"),
            (recipe.horizon is not None, "a residual horizon"),
            (recipe.history_mode != "own", "history_mode 'start'"),
            (custom_reference and recipe.residual, "a reference other than IDM or BC"),
        )
        if bad
    ]
    if problems:
        return None, (
            f"a recipe with {', '.join(problems)} has no saved form that `emdp-drive eval` can "
            "rebuild; save the model with model.save and evaluate it from Python with "
            "recipe.policy(PPO.load(path))"
        )
    try:
        layout = TaskLayout.from_task(task)
    except ConfigError as exc:  # e.g. a kernel that is not registered: no saved form
        return None, str(exc)
    builtin = task.observation_config.feature_names()
    inputs = list(builtin) if recipe.features is None else list(recipe.features)
    features = tuple(feature_spec(f) for f in task.features)
    task_columns = list(builtin) + [spec["name"] for spec in features]
    size = int(task.observation_size)
    if recipe.history is not None:
        history = EgoHistory(tuple(recipe.history))
        if any(spec["name"] == history.name for spec in features):
            return None, "the task already has an 'ego_history' feature"
        features += (history.spec(),)
        size += history.size
        inputs.append(history.name)
    policy: dict[str, Any] = {"kind": "plain", "inputs": inputs}
    if recipe.residual:
        scale = np.broadcast_to(np.asarray(recipe.scale, np.float64), (2,))
        policy = {
            "kind": "residual",
            "reference": "bc" if on_bc else "idm",
            "reference_options": {}
            if on_bc or not isinstance(reference, IDMPolicy)
            else {"desired_speed": reference.desired_speed},
            "scale": [float(v) for v in scale],
            "inputs": inputs,
        }
        if on_bc:  # BC reads the task's observation as it was fitted, without the history
            policy["reference_inputs"] = task_columns
            policy["reference_member"] = REFERENCE_MEMBER
    return replace(layout, features=features, observation_size=size, policy=policy), ""


class SavedRecipePolicy(Predictor):
    """A network saved by :meth:`TrainedDriving.save`, acting on the whole observation of the
    task its layout rebuilds: ``clip(IDM(obs) + scale * net(obs[:, inputs]), -1, 1)`` (kind
    ``"residual"``) or ``clip(net(obs[:, inputs]), -1, 1)`` (kind ``"plain"``), batched."""

    def __init__(self, model: Any, layout: Any, where: str = "model") -> None:
        from types import SimpleNamespace

        spec = layout.policy
        kind = spec.get("kind") if isinstance(spec, dict) else None
        if kind not in ("residual", "plain") or not isinstance(spec.get("inputs"), list):
            raise ConfigError(
                f"{where}: field 'policy' is {spec!r}; expected kind 'residual' or 'plain' with "
                "a list of inputs (re-save the model with TrainedDriving.save)"
            )
        if kind == "residual" and spec.get("reference") not in ("idm", "bc"):
            raise ConfigError(
                f"{where}: field 'policy.reference' is {spec.get('reference')!r}; only 'idm' "
                "and 'bc' are rebuilt from a file"
            )
        self.model, self.layout, self.kind = model, layout, kind
        self.columns = layout.columns(spec["inputs"], where)
        self.observation_shape = (int(layout.observation_size),)
        self.scale = _check_scale(tuple(spec.get("scale", (1.0, 1.0))))
        self.reference: Any = None
        self.reference_columns: np.ndarray | None = None
        if kind == "residual" and spec["reference"] == "bc":
            self.reference = _read_bc_member(where, spec.get("reference_member", REFERENCE_MEMBER))
            self.reference_columns = layout.columns(spec.get("reference_inputs", []), where)
        elif kind == "residual":
            shim = SimpleNamespace(
                observation_config=layout.observation,
                kernel=layout.make_kernel(),
                observation_size=layout.observation_size,
            )
            options = spec.get("reference_options") or {}
            if not isinstance(options, dict) or set(options) - {"desired_speed"}:
                raise ConfigError(
                    f"{where}: field 'policy.reference_options' is {options!r}; expected "
                    "{'desired_speed': 'hold' | 'leader' | 'limit' | a speed}"
                )
            self.reference = IDMPolicy(shim, **options)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        if single:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[1] != self.observation_shape[0]:
            raise ConfigError(
                f"SavedRecipePolicy: needs observations [B, {self.observation_shape[0]}], got "
                f"shape {np.shape(observation)}"
            )
        action, _ = self.model.predict(obs[:, self.columns], deterministic=deterministic)
        held = np.asarray(action, np.float32).reshape(obs.shape[0], -1)
        if self.reference is None:
            out = np.clip(held, -1.0, 1.0).astype(np.float32)
        else:
            seen = obs if self.reference_columns is None else obs[:, self.reference_columns]
            base, _ = self.reference.predict(seen, deterministic=True)
            total = np.asarray(base, np.float32) + self.scale * held
            out = np.clip(total, -1.0, 1.0).astype(np.float32)
        return out[0] if single else out


def _read_bc_member(where: str, member: str) -> Any:
    """The BC network stored as ``member`` of the recipe model file ``where``."""
    import tempfile
    import zipfile
    from pathlib import Path

    from .bc import BehaviourCloning

    try:
        with zipfile.ZipFile(where) as archive, tempfile.TemporaryDirectory() as folder:
            target = Path(folder) / "reference.pt"
            target.write_bytes(archive.read(member))
            return BehaviourCloning.load(target)
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise ConfigError(
            f"{where}: the BC reference ({member}) cannot be read ({type(exc).__name__}: "
            f"{exc}); re-save the model with TrainedDriving.save"
        ) from None


def planned_timesteps(steps: int, chunk: int, rollout: int) -> int:
    """The timesteps :func:`train_driving_ppo` really trains for ``steps`` asked in ``learn``
    calls of ``chunk`` each: every call rounds up to whole rollouts of ``rollout`` (``n_steps *
    num_envs``), and calls go on until ``steps`` is reached (40,000 in chunks of 8,000 with
    rollouts of 4,096 trains 5 x 8,192 = 40,960)."""
    per_call = -(-max(int(chunk), 1) // int(rollout)) * int(rollout)
    return -(-max(int(steps), 0) // per_call) * per_call


def _validate(validation: Any, policy: Any) -> tuple[float, np.ndarray | None]:
    """(validation ADE [m], per-episode shares or None) of ``policy``: a
    :class:`ValidationScorer` gives both, any other ``validation`` callable its summary's."""
    if isinstance(validation, ValidationScorer):
        summary, shares = validation.scored(policy)
        return summary["ade"], shares
    return validation(policy)["ade"], None


def _beats_start(shares: np.ndarray | None, start: np.ndarray | None, z: float) -> bool:
    """Whether a checkpoint's per-episode ADE shares are below the start's by more than ``z``
    standard errors of their paired differences (always, with ``z`` = 0 or no shares)."""
    if z <= 0 or shares is None or start is None or shares.shape != start.shape:
        return True
    difference = shares - start
    if difference.size < 2:
        return bool(difference.mean() < 0)
    error = difference.std(ddof=1) / np.sqrt(difference.size)
    return bool(difference.mean() < -z * error)


def _shard_options(
    train_logs: Any, recipe: DrivingRecipe, shard_logs: int | None, rotate_every: int | None
) -> dict[str, int]:
    """``{shard_logs, rotate_every}`` of :func:`train_driving_ppo` over a dataset trained shard
    by shard, or ``{}`` to train on ``train_logs`` whole (not a dataset, or one shard holds it)."""
    from ..dataset import LogDataset

    if not isinstance(train_logs, LogDataset):
        if shard_logs is None:
            return {}
        if not isinstance(train_logs, str | os.PathLike):
            raise ConfigError(
                "train_driving_ppo: 'shard_logs' needs train_logs to be a LogDataset or its "
                f"folder, got {type(train_logs).__name__}; e.g. LogDataset('data/')"
            )
        train_logs = LogDataset(train_logs)
    size = 64 if shard_logs is None else shard_logs
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ConfigError(f"train_driving_ppo: 'shard_logs' must be an int >= 1, got {size!r}")
    if size >= len(train_logs):
        return {}
    rollout = recipe.rollout_steps * recipe.num_envs
    every = max(rollout, recipe.steps * size // len(train_logs))
    return {"shard_logs": size, "rotate_every": every if rotate_every is None else rotate_every}


def train_driving_ppo(
    train_logs: Any,
    validation: ValidationScorer,
    *,
    ego: Any = "all",
    task_kwargs: dict[str, Any] | None = None,
    recipe: DrivingRecipe | None = None,
    seed: int = 0,
    init_from: Any = None,
    callbacks: Sequence[Any] = (),
    reference: Callable[[Any], Any] | None = None,
    progress: Any = False,
    shard_logs: int | None = None,
    rotate_every: int | None = None,
    prefetch: bool = True,
) -> TrainedDriving:
    """Train PPO on the eMDP of ``train_logs`` (egos ``ego``) by ``recipe``; checkpoints are
    scored by ``validation`` (a :class:`ValidationScorer` on logs not used for training).

    ``progress``: True or a label: one tqdm bar, with its ETA, over every checkpoint chunk;
    its total is the timesteps really trained (:attr:`DrivingRecipe.timesteps_trained`) and it
    shows the last checkpoint's validation ADE. A bar of the caller's (a
    :class:`~emdp_drive._progress.PlannedBar`, anything with ``update`` and ``set_postfix``)
    is advanced the same way and left open.

    ``init_from``: a :class:`~emdp_drive.baselines.bc.BehaviourCloning` whose MLP becomes the
    actor (plain PPO only, ``recipe.residual=False``). ``callbacks`` go to ``model.learn``.
    ``reference``: ``task -> policy`` under the residual (default
    :class:`~emdp_drive.baselines.reference.IDMPolicy`).

    Datasets larger than memory: with ``train_logs`` a :class:`~emdp_drive.dataset.LogDataset`
    (or, with ``shard_logs`` given, its folder) PPO trains on a
    :class:`~emdp_drive.baselines.decisions.ShardedDecisionVecEnv`: ``shard_logs`` logs
    resident at a time (default 64; the memory check of
    :class:`~emdp_drive.envs.task.DrivingTask` applies to each shard, and to two of them with
    ``prefetch``), swapped every ``rotate_every`` env-steps (default: one pass over the dataset
    in ``recipe.steps``, at least one rollout of ``rollout_steps x num_envs`` between swaps). A
    dataset that fits in one shard is trained whole. The saved model is the same as whole
    training's (its layout from shard 0's task: the observation resolved over the dataset).
    """
    import torch

    from .gamma import GammaAnnealingCallback

    recipe = recipe or DrivingRecipe()
    custom_reference = reference is not None and not (
        reference is IDMPolicy or isinstance(reference, IDMReference)
    )
    if init_from is not None and recipe.residual:
        raise ConfigError(
            "train_driving_ppo: 'init_from' (a BC actor) needs DrivingRecipe(residual=False)"
        )
    task_kwargs = dict(task_kwargs or {})
    task_kwargs.setdefault("terminations", ())
    from stable_baselines3.common.vec_env import VecMonitor

    from .decisions import AntitheticPolicy, DecisionVecEnv, _settings

    reference_factory = (reference or IDMPolicy) if recipe.residual else None
    task_features = task_kwargs.pop("features", None)
    shards = _shard_options(train_logs, recipe, shard_logs, rotate_every)
    env_type: Any = DecisionVecEnv
    if shards:
        from .decisions import ShardedDecisionVecEnv

        env_type = partial(ShardedDecisionVecEnv, prefetch=prefetch, **shards)
    inner = env_type(
        train_logs,
        recipe.num_envs,
        seed=seed,
        reference=reference_factory,
        twins=bool(recipe.twins),
        ego=ego,
        window=recipe.window,
        task_features=task_features,
        **_settings(recipe),
        **task_kwargs,
    )
    venv = tr._normalised(VecMonitor(inner), True, recipe.gamma)
    n_steps = recipe.rollout_steps
    batch_size = recipe.batch_size or min(1024, n_steps * recipe.num_envs)

    def make() -> Any:
        return tr.make_ppo(
            venv,
            seed=seed,
            gamma=recipe.gamma,
            n_steps=n_steps,
            batch_size=batch_size,
            n_epochs=recipe.n_epochs,
            learning_rate=recipe.learning_rate,
            use_sde=recipe.use_sde,
            sde_sample_freq=recipe.sde_sample_freq,
            **({"policy": AntitheticPolicy} if recipe.antithetic else {}),
            policy_kwargs={
                "log_std_init": float(np.max(recipe.log_std)),
                "net_arch": {"pi": list(recipe.net_arch), "vf": [64, 64]},
            },
        )

    model = make()
    if recipe.lr_decay != 1.0:
        end = recipe.learning_rate * recipe.lr_decay

        def schedule(_progress: float) -> float:
            done = min(model.num_timesteps / recipe.steps, 1.0)  # over all chunks, not one
            return recipe.learning_rate + (end - recipe.learning_rate) * done

        model.lr_schedule = schedule
    with torch.no_grad():  # one per action component (acceleration, steering)
        model.policy.log_std.copy_(torch.tensor(np.broadcast_to(recipe.log_std, (2,)).copy()))
    if init_from is not None:
        tr.init_actor_from_bc(model, init_from)
    else:
        tr.zero_action_mean(model)  # start exactly at the reference (IDM, or CV)
    if not recipe.action_bias:
        with torch.no_grad():
            model.policy.action_net.bias.zero_()
        model.policy.action_net.bias.requires_grad_(False)
    base = inner.task
    reference = reference_factory(base) if reference_factory is not None else None

    def wrap(learner: Any) -> Any:
        if recipe.stateless:  # works on any env, one observation or a batch
            if reference is None:
                return learner
            return ResidualPolicy(learner, reference, recipe.scale)
        return recipe.policy(learner, reference=reference_factory)

    policy = wrap(model)
    extra = list(callbacks)
    if recipe.twins:
        from .decisions import TwinAdvantages

        extra.append(TwinAdvantages("advantage" if recipe.twins == "advantage" else "return"))
    if recipe.anneal_gamma:
        extra.append(GammaAnnealingCallback(0.0, recipe.gamma, fraction=0.8))
    chunk = recipe.chunk
    bar = None
    if isinstance(progress, (bool, str)):
        if progress:
            label = progress if isinstance(progress, str) else "PPO (eMDP)"
            bar = tr.ProgressBar(label, total=recipe.timesteps_trained)
    elif progress is not None:
        bar = tr.ProgressBar(bar=progress)
    if bar is not None:
        extra.append(bar)
    started = time.perf_counter()
    try:
        start_ade, start_shares = _validate(validation, policy)
        curve = [(0, start_ade)]
        best_ade, best_step = start_ade, 0
        best_state = {k: v.clone() for k, v in model.policy.state_dict().items()}
        while model.num_timesteps < recipe.steps:
            model.learn(chunk, reset_num_timesteps=False, callback=extra or None)
            ade, shares = _validate(validation, policy)
            curve.append((int(model.num_timesteps), ade))
            if bar is not None:
                bar.set_postfix(val_ade=f"{ade:.2f} m")
            if ade < best_ade and _beats_start(shares, start_shares, recipe.selection_z):
                best_ade, best_step = ade, int(model.num_timesteps)
                best_state = {k: v.clone() for k, v in model.policy.state_dict().items()}
    finally:
        if bar is not None:
            bar.close()
    last = make()
    last.policy.load_state_dict(model.policy.state_dict())
    with torch.no_grad():
        model.policy.load_state_dict(best_state)
    layout, layout_problem = recipe_layout(base, recipe, custom_reference, reference)
    return TrainedDriving(
        policy=policy,
        last=wrap(last),
        model=model,
        reference=reference if reference is not None else ConstantVelocityPolicy(base),
        curve=curve,
        selected_step=best_step,
        seconds=time.perf_counter() - started,
        layout=layout,
        layout_problem=layout_problem,
    )
