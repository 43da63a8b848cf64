"""Behaviour cloning (BC): a supervised torch policy on (observation, expert action) pairs.

The paper's baseline (Sec. 6): the same demonstrations as the eMDP agent, but fitted as a
supervised problem, blind to what an action does to the state (App. F). Pairs come from the
expert's own states:

* driving (:func:`driving_expert_pairs`): the observation at every logged ego state (the eMDP
  reset pinned at each (episode, t)) and the action the inverse bicycle kernel gives for the
  logged step ``t -> t+1`` (``KinematicBicycle.inverse(match="heading")``, normalised to
  [-1, 1]); exact for logs the kernel produced.
* games (:func:`game_expert_pairs`): the observation along each demonstration (expert replay,
  so frame stacks are the expert's) and the demonstrator's *recorded* action in its own action
  set. Evaluation in the eMDP maps it to the agent's set with ``GamePort.demo_to_agent``.

A fitted :class:`BehaviourCloning` predicts like an SB3 model and saves to one file
(``torch.save`` of the state dict and its config, written atomically).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .._atomic import atomic_write
from .._progress import progress_bar
from ..core import StitchedSim
from ..errors import ConfigError, import_extra
from ..layout import TaskLayout
from ..registry import ModelFormat
from ._policy import Predictor
from .reference import ExpertReplayPolicy, _batch_size

__all__ = [
    "MODEL_FORMAT",
    "BCConfig",
    "BehaviourCloning",
    "driving_expert_pairs",
    "expert_pairs",
    "game_expert_pairs",
    "read_bc_layout",
]

FORMAT = "emdp_drive.BehaviourCloning/1"


def _torch() -> Any:
    return import_extra(
        "torch",
        "behaviour cloning needs torch; install the training extra: pip install 'emdp_drive[train]'",
    )


@dataclass(frozen=True, slots=True)
class BCConfig:
    """Hyper-parameters of :class:`BehaviourCloning`.

    Attributes:
        hidden: widths of the MLP's hidden layers (vector observations).
        epochs: passes over the pairs.
        batch_size: pairs per gradient step.
        learning_rate: initial Adam step size, decayed linearly to 0 (paper App. L: 7e-4).
        weight_decay: Adam's L2 penalty.
        seed: seeds the initial weights and the minibatch order.
        device: torch device.
    """

    hidden: tuple[int, ...] = (64, 64)
    epochs: int = 30
    batch_size: int = 256
    learning_rate: float = 7e-4
    weight_decay: float = 0.0
    seed: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if any(h < 1 for h in self.hidden):
            raise ConfigError(
                f"BCConfig: field 'hidden' must hold positive widths, got {self.hidden}"
            )
        for name in ("epochs", "batch_size"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(
                    f"BCConfig: field {name!r} must be >= 1, got {getattr(self, name)}"
                )
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ConfigError(
                f"BCConfig: field 'learning_rate' must be > 0, got {self.learning_rate}"
            )
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ConfigError(
                f"BCConfig: field 'weight_decay' must be >= 0, got {self.weight_decay}"
            )


def _is_image(shape: tuple[int, ...]) -> bool:
    return len(shape) == 3


def _build_network(obs_shape: tuple[int, ...], num_outputs: int, config: BCConfig) -> Any:
    """An MLP for vector observations, the paper's Table 1 CNN for ``[C, H, W]`` uint8 frames."""
    torch = _torch()
    nn = torch.nn
    if _is_image(obs_shape):
        try:
            from ..games.cnn import PaperCNN
        except ImportError:
            PaperCNN = None
        if PaperCNN is not None:
            space = gym.spaces.Box(0, 255, obs_shape, np.uint8)
            extractor = PaperCNN(space, features_dim=512)
            return nn.Sequential(extractor, nn.Linear(512, num_outputs))
        channels = obs_shape[0]
        trunk = nn.Sequential(
            nn.Conv2d(channels, 32, 8, stride=4),
            nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2),
            nn.ReLU(),
            nn.Conv2d(64, 64, 2, stride=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            width = trunk(torch.zeros((1, *obs_shape))).shape[1]
        return nn.Sequential(trunk, nn.Linear(width, 512), nn.ReLU(), nn.Linear(512, num_outputs))
    if len(obs_shape) != 1:
        raise ConfigError(
            f"BehaviourCloning: observations must be [F] or [C, H, W], got {obs_shape}"
        )
    layers: list[Any] = []
    width = obs_shape[0]
    for hidden in config.hidden:
        layers += [nn.Linear(width, hidden), nn.Tanh()]
        width = hidden
    layers.append(nn.Linear(width, num_outputs))
    return nn.Sequential(*layers)


@dataclass
class BehaviourCloning(Predictor):
    """A BC policy: ``predict(obs) -> (action, None)`` like SB3.

    Attributes:
        observation_shape: shape of one observation (``[F]`` float32 or ``[C, H, W]`` uint8).
        action_kind: ``"continuous"`` (tanh outputs in [-1, 1], fitted by mean squared error) or
            ``"discrete"`` (logits over ``num_actions`` classes, fitted by cross-entropy).
        num_actions: action dimension (continuous) or number of classes (discrete).
        action_map: for discrete policies trained in another action set (the games'
            demonstrator set): ``action_map[k]`` is the env action that class ``k`` is played
            as; None plays classes as they are.
        config: the training hyper-parameters.
    """

    observation_shape: tuple[int, ...]
    action_kind: str
    num_actions: int
    action_map: tuple[int, ...] | None = None
    config: BCConfig = field(default_factory=BCConfig)
    history: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.observation_shape = tuple(int(s) for s in self.observation_shape)
        if self.action_kind not in ("continuous", "discrete"):
            raise ConfigError(
                f"BehaviourCloning: 'action_kind' must be 'continuous' or 'discrete', got {self.action_kind!r}"
            )
        if int(self.num_actions) < 1:
            raise ConfigError(
                f"BehaviourCloning: 'num_actions' must be >= 1, got {self.num_actions}"
            )
        if self.action_map is not None:
            self.action_map = tuple(int(a) for a in self.action_map)
            if len(self.action_map) != self.num_actions:
                raise ConfigError(
                    f"BehaviourCloning: 'action_map' needs {self.num_actions} entries, got {len(self.action_map)}"
                )
        torch = _torch()
        torch.manual_seed(self.config.seed)
        self.network = _build_network(self.observation_shape, int(self.num_actions), self.config)
        self.network.to(self.config.device)

    # -- data ------------------------------------------------------------------------------------

    def _tensor(self, observations: np.ndarray) -> Any:
        torch = _torch()
        array = np.asarray(observations)
        if _is_image(self.observation_shape):
            # uint8 frames -> [0, 1], as SB3 does for image spaces
            return torch.as_tensor(array, dtype=torch.float32, device=self.config.device) / 255.0
        return torch.as_tensor(array, dtype=torch.float32, device=self.config.device)

    def fit(
        self, observations: np.ndarray, actions: np.ndarray, progress: bool = False
    ) -> list[float]:
        """Fit on ``observations`` ``[P, *obs]`` and expert ``actions`` (``[P, A]`` in [-1, 1] or
        ``[P]`` class indices). Returns the mean loss of every epoch (also kept in ``history``)."""
        torch = _torch()
        observations = np.asarray(observations)
        actions = np.asarray(actions)
        if observations.shape[1:] != self.observation_shape:
            raise ConfigError(
                f"BehaviourCloning.fit: observations have shape {observations.shape[1:]}, the "
                f"policy expects {self.observation_shape}"
            )
        if len(observations) != len(actions) or len(actions) == 0:
            raise ConfigError(
                f"BehaviourCloning.fit: need as many actions as observations (> 0), got "
                f"{len(actions)} and {len(observations)}"
            )
        if self.action_kind == "discrete":
            if actions.ndim != 1 or np.any(actions < 0) or np.any(actions >= self.num_actions):
                raise ConfigError(
                    f"BehaviourCloning.fit: discrete actions must be [P] indices in 0..{self.num_actions - 1}"
                )
            targets = torch.as_tensor(actions, dtype=torch.int64, device=self.config.device)
        else:
            if actions.shape != (len(actions), self.num_actions) or not np.all(
                np.isfinite(actions)
            ):
                raise ConfigError(
                    f"BehaviourCloning.fit: continuous actions must be finite [P, {self.num_actions}]"
                )
            targets = torch.as_tensor(actions, dtype=torch.float32, device=self.config.device)
        config = self.config
        rng = np.random.default_rng(config.seed)
        optimizer = torch.optim.Adam(
            self.network.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
        )
        batches_per_epoch = math.ceil(len(actions) / config.batch_size)
        total = config.epochs * batches_per_epoch
        scheduler = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda k: max(0.0, 1.0 - k / total)
        )
        bar = progress_bar(progress, total=config.epochs, desc="behaviour cloning", unit="epoch")
        self.network.train()
        for _ in range(config.epochs):
            order = rng.permutation(len(actions))
            losses = []
            for start in range(0, len(order), config.batch_size):
                index = order[start : start + config.batch_size]
                output = self.network(self._tensor(observations[index]))
                loss = self._loss(output, targets[index])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                scheduler.step()
                losses.append(float(loss.detach()) * len(index))
            self.history.append(sum(losses) / len(order))
            bar.update(1)
            bar.set_postfix(loss=f"{self.history[-1]:.4g}")
        bar.close()
        self.network.eval()
        return list(self.history)

    def _loss(self, output: Any, target: Any) -> Any:
        torch = _torch()
        if self.action_kind == "discrete":
            return torch.nn.functional.cross_entropy(output, target)
        return torch.nn.functional.mse_loss(torch.tanh(output), target)

    # -- acting ----------------------------------------------------------------------------------

    def predict_classes(self, observation: np.ndarray) -> np.ndarray:
        """Discrete policies: ``[B]`` the most likely class in the *training* action set."""
        if self.action_kind != "discrete":
            raise ConfigError("BehaviourCloning.predict_classes: only for discrete policies")
        torch = _torch()
        with torch.no_grad():
            logits = self.network(self._tensor(observation))
        return logits.argmax(dim=1).cpu().numpy().astype(np.int64)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        """The action for one observation or a batch, in the env's action set (discrete classes
        go through ``action_map``). BC acts by the mode of its fit (App. F), so ``deterministic``
        is accepted for SB3 compatibility and ignored."""
        torch = _torch()
        batch = _batch_size(observation, self.observation_shape)
        batched = np.asarray(observation)[None] if batch is None else np.asarray(observation)
        if self.action_kind == "discrete":
            action = self.predict_classes(batched)
            if self.action_map is not None:
                action = np.asarray(self.action_map, np.int64)[action]
        else:
            with torch.no_grad():
                action = torch.tanh(self.network(self._tensor(batched))).cpu().numpy()
            action = action.astype(np.float32)
        return action[0] if batch is None else action

    # -- files -----------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str], *, layout: Any = None) -> Path:
        """Write the weights and config to ``path`` atomically (temp file, then rename).

        ``layout``: the :class:`~emdp_drive.layout.TaskLayout` of the env the policy was fitted
        for, or that env itself (its layout is taken); stored as the ``"layout"`` entry so
        ``emdp-drive eval`` and :func:`~emdp_drive.layout.load_policy` rebuild that task.
        """
        torch = _torch()
        path = Path(path)
        if layout is not None and not isinstance(layout, TaskLayout):
            layout = TaskLayout.from_env(layout)
        payload = {
            "format": FORMAT,
            "observation_shape": list(self.observation_shape),
            "action_kind": self.action_kind,
            "num_actions": int(self.num_actions),
            "action_map": None if self.action_map is None else list(self.action_map),
            "config": {**asdict(self.config), "hidden": list(self.config.hidden)},
            "history": [float(h) for h in self.history],
            "state_dict": {k: v.detach().cpu() for k, v in self.network.state_dict().items()},
            "layout": None if layout is None else layout.to_dict(),
        }
        return atomic_write(path, lambda tmp: torch.save(payload, tmp))

    @classmethod
    def load(cls, path: str | os.PathLike[str], device: str | None = None) -> BehaviourCloning:
        """Read a policy written by :meth:`save`; :class:`ConfigError` names the file otherwise."""
        torch = _torch()
        path = Path(path)
        if not path.exists():
            raise ConfigError(
                f"{path}: no such BC policy file; train one and save it with .save(path)"
            )
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:
            raise ConfigError(
                f"{path}: not a BC policy file ({type(exc).__name__}: {exc})"
            ) from None
        if not isinstance(payload, dict) or payload.get("format") != FORMAT:
            raise ConfigError(
                f"{path}: field 'format' is not {FORMAT!r}; this file was not written by "
                "BehaviourCloning.save"
            )
        config_fields = dict(payload["config"])
        if device is not None:
            config_fields["device"] = device
        policy = cls(
            observation_shape=tuple(payload["observation_shape"]),
            action_kind=payload["action_kind"],
            num_actions=int(payload["num_actions"]),
            action_map=payload["action_map"],
            config=BCConfig(**config_fields),
            history=list(payload["history"]),
        )
        policy.network.load_state_dict(payload["state_dict"])
        policy.network.eval()
        return policy

    # -- construction from an env ---------------------------------------------------------------

    @classmethod
    def for_env(cls, env: Any, config: BCConfig | None = None) -> BehaviourCloning:
        """An untrained policy shaped for ``env`` (an EgoReplayEnv or a GameEnv): continuous or
        discrete like the env for driving; the demonstrator's action set for the games."""
        base = env.unwrapped if isinstance(env, gym.Env) else env
        shape = tuple(base.observation_space.shape)
        config = config or BCConfig()
        if hasattr(base, "game"):
            demo_set = len(base.game.demo_actions)
            mapping = base.game.demo_to_agent(np.arange(demo_set, dtype=np.int64))
            return cls(shape, "discrete", demo_set, tuple(int(a) for a in mapping), config)
        space = base.action_space
        if isinstance(space, gym.spaces.Discrete):
            return cls(shape, "discrete", int(space.n), None, config)
        return cls(shape, "continuous", int(np.prod(space.shape)), None, config)


def driving_expert_pairs(env: Any, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(observations ``[P, F]`` float32, expert actions) at every logged ego state of the env's
    demonstrations, P = sum over episodes of (length - 1).

    The observation is the env's own (same layout, same replayed traffic) with the ego placed at
    the logged state ``s_r,e[t]``; the action takes ``s_r,e[t]`` to ``s_r,e[t+1]`` by the inverse
    bicycle (``match="heading"``), normalised to [-1, 1] (``[P, 2]``). For a discrete env it is
    the index of the nearest meta-action (``[P]``).
    """
    from ..observation import observe

    base = env.unwrapped if isinstance(env, gym.Env) else env
    task = getattr(base, "task", base)
    if not hasattr(task, "demos") or not hasattr(task, "kernel"):
        raise ConfigError(
            f"driving_expert_pairs: expected an EgoReplayEnv or DrivingTask, got {type(base).__name__}"
        )
    if task.steps_per_action != 1:
        raise ConfigError(
            "driving_expert_pairs: the env holds each action for "
            f"{task.steps_per_action} log steps; BC pairs need steps_per_action=1 (one inverse "
            "kernel step per action)"
        )
    demos = task.demos
    episode = np.concatenate([np.full(n - 1, e, np.int64) for e, n in enumerate(demos.lengths)])
    step = np.concatenate([np.arange(n - 1, dtype=np.int64) for n in demos.lengths])
    states = demos.responsive[episode, step]
    following = demos.responsive[episode, step + 1]
    inverse = task.kernel.inverse(states, following, match="heading")
    actions = task.kernel.normalise_action(inverse.action).astype(np.float32)
    if task.action_kind == "discrete":
        gaps = np.linalg.norm(actions[:, None, :] - task.meta_actions[None], axis=-1)
        actions = np.argmin(gaps, axis=1).astype(np.int64)

    # a throw-away sim over the same demonstrations, pinned at each (episode, t)
    size = min(chunk, len(episode))
    sim = StitchedSim(demos, task.kernel, num_slots=size, reward_terms=(), seed=0)
    observations = np.zeros((len(episode), task.observation_size), np.float32)
    for start in range(0, len(episode), size):
        stop = min(start + size, len(episode))
        pad = size - (stop - start)
        pin_episode = np.concatenate([episode[start:stop], np.repeat(episode[stop - 1], pad)])
        pin_step = np.concatenate([step[start:stop], np.repeat(step[stop - 1], pad)])
        sim.reset(episode=pin_episode, start=pin_step)
        obs = observe(
            sim.responsive,
            sim.episode_info["ego_length"],
            sim.episode_info["ego_width"],
            sim.unresponsive,
            task.observation_config,
            lanes=task.lane_inputs(sim.episode),
        )
        if task.features:  # the task's own features after the built-in groups
            extra = task.feature_values(
                sim.responsive, sim.episode, sim.step_index, lambda: sim.unresponsive
            )
            obs = np.concatenate([obs, extra], axis=1)
        observations[start:stop] = obs[: stop - start]
    return observations, actions


def game_expert_pairs(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """(observations ``[P, *obs]``, demonstrator actions ``[P]`` int64 in the demonstrator's own
    set) along every demonstration of a :class:`~emdp_drive.games.env.GameEnv`.

    Each demonstration is replayed from its first step with the recorded actions mapped to the
    agent's set (which reproduces it exactly), so frame stacks are the expert's own history. If
    an episode ends early, the replay resumes pinned at the next step.
    """
    base = env.unwrapped if isinstance(env, gym.Env) else env
    if not hasattr(base, "recording"):
        raise ConfigError(f"game_expert_pairs: expected a GameEnv, got {type(base).__name__}")
    recording = base.recording
    expert = ExpertReplayPolicy(base)
    observations, actions = [], []
    for e in range(recording.num_episodes):
        length = int(recording.lengths[e])
        t = 0
        while t < length - 1:
            obs, _ = base.reset(options={"episode": e, "start": t})
            while t < length - 1:
                observations.append(obs)
                actions.append(int(recording.demo_actions[e, t]))
                obs, _, terminated, truncated, _ = base.step(expert.expert_actions()[0])
                t += 1
                if terminated or truncated:
                    break
    return np.stack(observations), np.asarray(actions, np.int64)


def expert_pairs(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`game_expert_pairs` for a GameEnv, :func:`driving_expert_pairs` otherwise."""
    base = env.unwrapped if isinstance(env, gym.Env) else env
    if hasattr(base, "recording") and hasattr(base, "game"):
        return game_expert_pairs(base)
    return driving_expert_pairs(base)


def read_bc_layout(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The ``"layout"`` entry of a BC file written by :meth:`BehaviourCloning.save` (a
    :meth:`~emdp_drive.layout.TaskLayout.to_dict` object), or None when it has none."""
    torch = _torch()
    try:
        payload = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ConfigError(f"{path}: not a BC policy file ({type(exc).__name__}: {exc})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ConfigError(f"{path}: field 'format' is not {FORMAT!r}; not a BC policy file")
    layout = payload.get("layout")
    return layout if isinstance(layout, dict) else None


MODEL_FORMAT = ModelFormat(BehaviourCloning.load, read_bc_layout, "BC policy")
"""How :func:`~emdp_drive.layout.load_policy` reads a ``.pt`` (registered as model format
``".pt"`` by :mod:`emdp_drive.baselines`)."""
