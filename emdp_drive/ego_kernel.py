"""Ego kernels: the :class:`EgoKernel` contract, :class:`KinematicBicycle` (the default) and
:class:`Unicycle`, each with its exact inverse and its action scaling.

State ``s_r = (x [m], y [m], heading [rad, CCW from +x], speed [m/s])`` at the box centre, in
float64 (the kernel is where rounding would accumulate). Physical action
``(acceleration [m/s^2], steering angle [rad] of the front wheel)``.

Forward step (explicit Euler, the scheme of highway-env's ``Vehicle.step``)::

    beta  = atan( lr / (lf + lr) * tan(delta) )          slip angle at the reference point
    x'    = x + v * cos(psi + beta) * dt
    y'    = y + v * sin(psi + beta) * dt
    psi'  = psi + v / lr * sin(beta) * dt
    v'    = clip(v + a * dt, v_min, v_max)

with ``a`` clipped to ``[-max_brake, max_accel]`` and ``delta`` to ``[-max_steer, max_steer]``.
With ``lf = lr = L / 2`` this is highway-env's model (``beta = atan(tan(delta) / 2)``,
``psi' = psi + v sin(beta) / (L / 2) dt``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

from .errors import ConfigError
from .registry import KERNELS

__all__ = [
    "META_ACTIONS",
    "BicycleParams",
    "EgoKernel",
    "InverseResult",
    "KinematicBicycle",
    "Unicycle",
    "UnicycleParams",
]


@dataclass(frozen=True, slots=True)
class BicycleParams:
    """Parameters of :class:`KinematicBicycle`.

    Attributes:
        lf: distance from the reference point (box centre) to the front axle [m].
        lr: distance from the reference point to the rear axle [m].
        max_steer: largest front-wheel steering angle magnitude [rad].
        max_accel: largest acceleration [m/s^2].
        max_brake: largest deceleration, a positive number [m/s^2].
        min_speed: lowest speed [m/s] (0 forbids reversing).
        max_speed: highest speed [m/s].
        dt: step [s]; must equal the log's dt when used in an eMDP.
        inverse_min_speed: below this speed [m/s] the inverse cannot tell the steering from the
            motion and returns steering 0 (Waymax uses 0.6 m/s for the same reason).
        action_accel: the policy's normalised acceleration ±1 means ±action_accel [m/s^2].
            Symmetric on purpose: with +1 = max_accel and -1 = -max_brake, zero-mean
            exploration noise brakes on average and a Gaussian policy learns a biased mean.
            The physical limits above still clip the result. Default 5 m/s^2 (= the default
            max_accel; SUMO and highway-env drivers rarely exceed 4.5 m/s^2).
        action_steer: the policy's normalised steering ±1 means ±action_steer [rad]; None =
            ``max_steer``.
    """

    lf: float = 2.5
    lr: float = 2.5
    max_steer: float = np.pi / 4
    max_accel: float = 5.0
    max_brake: float = 8.0
    min_speed: float = 0.0
    max_speed: float = 40.0
    dt: float = 0.1
    inverse_min_speed: float = 0.5
    action_accel: float = 5.0
    action_steer: float | None = None

    def __post_init__(self) -> None:
        for name in ("lf", "lr", "max_accel", "max_brake", "dt", "action_accel"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(
                    f"BicycleParams: field {name!r} must be a positive number, got {value}"
                )
        if not (np.isfinite(self.max_steer) and 0 < self.max_steer < np.pi / 2):
            raise ConfigError(
                f"BicycleParams: field 'max_steer' must be in (0, pi/2) rad, got {self.max_steer}"
            )
        if not (np.isfinite(self.min_speed) and np.isfinite(self.max_speed)) or not (
            self.min_speed < self.max_speed
        ):
            raise ConfigError(
                f"BicycleParams: need min_speed < max_speed, got {self.min_speed}, {self.max_speed}"
            )
        if not (np.isfinite(self.inverse_min_speed) and self.inverse_min_speed >= 0):
            raise ConfigError("BicycleParams: field 'inverse_min_speed' must be >= 0")
        if self.action_steer is not None and not (
            np.isfinite(self.action_steer) and 0 < self.action_steer <= self.max_steer
        ):
            raise ConfigError(
                f"BicycleParams: field 'action_steer' must be in (0, max_steer = {self.max_steer}] "
                f"rad or None, got {self.action_steer}"
            )

    @property
    def action_scale(self) -> tuple[float, float]:
        """(acceleration [m/s^2], steering [rad]) that the normalised action ±1 stands for."""
        steer = self.max_steer if self.action_steer is None else self.action_steer
        return (float(self.action_accel), float(steer))

    @classmethod
    def highway_env(cls, length: float = 5.0, dt: float = 1 / 15) -> BicycleParams:
        """highway-env's vehicle: lf = lr = L/2, |delta| <= pi/4, |a| <= 5, |v| <= 40 m/s."""
        return cls(
            lf=length / 2,
            lr=length / 2,
            max_steer=np.pi / 4,
            max_accel=5.0,
            max_brake=5.0,
            min_speed=-40.0,
            max_speed=40.0,
            dt=dt,
        )


META_ACTIONS = np.array(
    [
        [0.0, 0.0],  # idle
        [1.0, 0.0],  # faster
        [-1.0, 0.0],  # slower
        [0.0, 0.5],  # steer left
        [0.0, -0.5],  # steer right
        [0.5, 0.25],
        [0.5, -0.25],
        [-0.5, 0.25],
        [-0.5, -0.25],
    ],
    dtype=np.float32,
)
"""Default discrete meta-actions as normalised (acceleration, steering) in [-1, 1]^2."""


@runtime_checkable
class EgoKernel(Protocol):
    """What :class:`~emdp_drive.envs.task.DrivingTask` needs of an ego kernel: the driving form of
    :class:`emdp_drive.core.Kernel`. State ``[B, 4]`` = (x [m], y [m], heading [rad], speed
    [m/s]); physical actions ``[B, 2]``; the policy's normalised actions ``[B, 2]`` in [-1, 1].

    Any object with these members works (no base class); ``compiled_params`` returning None
    means the compiled step cannot run it and the task uses the NumPy path (saying so once).
    """

    @property
    def dt(self) -> float:
        """Step [s]; must equal the logs' dt."""
        ...

    @property
    def action_scale(self) -> tuple[float, float]:
        """The physical action that the normalised action +1 stands for, per component."""
        ...

    def scale_action(self, normalised: np.ndarray) -> np.ndarray:
        """Normalised ``[..., 2]`` -> physical ``[..., 2]``."""
        ...

    def normalise_action(self, physical: np.ndarray) -> np.ndarray:
        """Physical ``[..., 2]`` -> normalised ``[..., 2]`` in [-1, 1]."""
        ...

    def forward(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``state`` [B, 4], physical ``action`` [B, 2] -> next state [B, 4]."""
        ...

    def step(
        self, responsive: np.ndarray, unresponsive: Mapping[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """The core's :class:`~emdp_drive.core.Kernel` interface."""
        ...

    def inverse(
        self,
        state: np.ndarray,
        next_state: np.ndarray,
        *,
        match: str = "heading",
        next_speed: np.ndarray | None = None,
    ) -> InverseResult:
        """The physical action that takes ``state`` to ``next_state`` (the BC labels)."""
        ...

    def track(
        self, state: np.ndarray, target: np.ndarray, following: np.ndarray, last: np.ndarray
    ) -> np.ndarray:
        """Physical ``[B, 2]`` closed-loop action towards the logged ``target`` [B, 4] (next
        step) and ``following`` [B, 4] (the step after; ``last`` [B] bool where ``target`` is
        the log's last step): the expert replay controller."""
        ...

    def compiled_params(self) -> np.ndarray | None:
        """The compiled step's parameter vector (``_fused.Param``), or None."""
        ...


@dataclass(frozen=True, slots=True)
class InverseResult:
    """The inverse kernel's answer for B transitions.

    Attributes:
        acceleration: ``[B]`` float64 [m/s^2], clipped to the limits.
        steering: ``[B]`` float64, the second action component clipped to the limits: the
            steering angle [rad] of the bicycle, the yaw rate [rad/s] of the unicycle.
        reachable: ``[B]`` bool, True when neither value had to be clipped (and the speed was
            high enough to determine the steering).
    """

    acceleration: np.ndarray
    steering: np.ndarray
    reachable: np.ndarray

    @property
    def action(self) -> np.ndarray:
        """``[B, 2]`` physical action (acceleration, steering)."""
        return np.stack([self.acceleration, self.steering], axis=-1)


_Params = TypeVar("_Params", "BicycleParams", "UnicycleParams")


class _EulerKernel(Generic[_Params]):
    """What the built-in kernels share: typed parameters (``_params_type``, its defaults when
    None), the :class:`~emdp_drive.core.Kernel` interface and the explicit-Euler speed update
    ``v' = clip(v + a dt, v_min, v_max)``."""

    _params_type: ClassVar[type]
    params: _Params

    def __init__(self, params: _Params | None = None) -> None:
        kind = self._params_type
        if params is not None and not isinstance(params, kind):
            raise ConfigError(
                f"{type(self).__name__}: 'params' must be {kind.__name__}, got "
                f"{type(params).__name__}"
            )
        self.params = params or kind()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"

    @property
    def dt(self) -> float:
        """Step [s]."""
        return float(self.params.dt)

    def forward(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def step(
        self, responsive: np.ndarray, unresponsive: Mapping[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """The :class:`~emdp_drive.core.Kernel` interface: the ego ignores the replayed traffic."""
        return self.forward(responsive, action)

    def _begin_forward(
        self, state: np.ndarray, action: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``state`` and ``action`` as float64, the acceleration clipped to the limits and the
        empty ``[B, 4]`` next state."""
        p = self.params
        state = np.asarray(state, np.float64)
        action = np.asarray(action, np.float64)
        accel = np.clip(action[..., 0], -p.max_brake, p.max_accel)
        out = np.empty(np.broadcast_shapes(state.shape, action.shape[:-1] + (4,)), np.float64)
        return state, action, accel, out

    def _new_speed(self, speed: np.ndarray, accel: np.ndarray) -> np.ndarray:
        p = self.params
        return np.clip(speed + accel * p.dt, p.min_speed, p.max_speed)

    def _begin_inverse(
        self, match: str, state: np.ndarray, next_state: np.ndarray, next_speed: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Check ``match``; ``state`` and ``next_state`` as float64, the raw acceleration
        ``(v' - v) / dt`` (``next_speed`` overrides ``v'``) and that acceleration clipped."""
        if match not in ("heading", "position"):
            raise ConfigError(
                f"{type(self).__name__}.inverse: 'match' must be 'heading' or 'position', got "
                f"{match!r}"
            )
        p = self.params
        state = np.asarray(state, np.float64)
        next_state = np.asarray(next_state, np.float64)
        target_speed = (
            next_state[..., 3] if next_speed is None else np.asarray(next_speed, np.float64)
        )
        raw_accel = (target_speed - state[..., 3]) / p.dt
        return state, next_state, raw_accel, np.clip(raw_accel, -p.max_brake, p.max_accel)


class KinematicBicycle(_EulerKernel[BicycleParams]):
    """The batched kinematic bicycle; see the module docstring for the equations.

    As a :class:`emdp_drive.core.Kernel`, :meth:`step` takes *physical* actions ``[B, 2]``; use
    :meth:`scale_action` to map normalised ``[-1, 1]^2`` actions first.
    """

    _params_type = BicycleParams

    @property
    def action_scale(self) -> tuple[float, float]:
        """(acceleration [m/s^2], steering [rad]) of the normalised action +1."""
        return self.params.action_scale

    def compiled_params(self) -> np.ndarray:
        """``_fused.Param`` order: lf, lr, max_steer, max_accel, max_brake, v_min, v_max, dt."""
        p = self.params
        return np.array(
            [p.lf, p.lr, p.max_steer, p.max_accel, p.max_brake, p.min_speed, p.max_speed, p.dt],
            np.float64,
        )

    def track(
        self, state: np.ndarray, target: np.ndarray, following: np.ndarray, last: np.ndarray
    ) -> np.ndarray:
        """Steer towards the logged next position (``inverse(match="position")``) and choose
        the acceleration whose new speed covers the logged displacement of the following step,
        so that under the explicit-Euler step the ego lands on the logged positions; an ego
        that rolled past a stopped expert waits. The step clips it to the kernel's limits."""
        dt = self.params.dt
        steer = self.inverse(state, target, match="position").steering
        # where this step will put the ego (explicit Euler: position uses the current speed)
        landing = self.forward(state, np.stack([np.zeros_like(steer), steer], -1))
        gap = following[:, :2] - landing[:, :2]
        ahead = gap[:, 0] * np.cos(landing[:, 2]) + gap[:, 1] * np.sin(landing[:, 2]) > 0
        next_speed = np.where(ahead, np.hypot(gap[:, 0], gap[:, 1]), 0.0) / dt
        same = np.all(following == target, axis=-1)  # the log's last step: hold its speed
        next_speed = np.where(same, target[:, 3], next_speed)
        accel = np.clip(
            (next_speed - state[:, 3]) / dt, -self.params.max_brake, self.params.max_accel
        )
        return np.stack([accel, steer], -1)

    # -- actions -------------------------------------------------------------------------------

    def scale_action(self, normalised: np.ndarray) -> np.ndarray:
        """``[B, 2]`` in [-1, 1] -> physical (acceleration [m/s^2], steering [rad]).

        Symmetric: ±1 is ± :attr:`BicycleParams.action_scale`; :meth:`forward` then clips to
        the physical limits (``max_brake`` / ``max_accel`` / ``max_steer``).
        """
        accel_scale, steer_scale = self.params.action_scale
        u = np.clip(np.asarray(normalised, np.float64), -1.0, 1.0)
        return np.stack([u[..., 0] * accel_scale, u[..., 1] * steer_scale], axis=-1)

    def normalise_action(self, physical: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`scale_action` (values outside the limits are clipped to [-1, 1])."""
        accel_scale, steer_scale = self.params.action_scale
        a = np.asarray(physical, np.float64)
        return np.clip(np.stack([a[..., 0] / accel_scale, a[..., 1] / steer_scale], -1), -1.0, 1.0)

    # -- forward ----------------------------------------------------------------------------------

    def forward(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """One step: ``state`` [B, 4] (x, y, heading, speed), physical ``action`` [B, 2] ->
        next state [B, 4] float64, heading wrapped to [-pi, pi)."""
        p = self.params
        state, action, accel, out = self._begin_forward(state, action)
        steer = np.clip(action[..., 1], -p.max_steer, p.max_steer)
        x, y, heading, speed = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
        beta = np.arctan(p.lr / (p.lf + p.lr) * np.tan(steer))
        direction = heading + beta
        out[..., 0] = x + speed * np.cos(direction) * p.dt
        out[..., 1] = y + speed * np.sin(direction) * p.dt
        new_heading = heading + speed / p.lr * np.sin(beta) * p.dt
        out[..., 2] = (new_heading + np.pi) % (2 * np.pi) - np.pi
        out[..., 3] = self._new_speed(speed, accel)
        return out

    # -- inverse ----------------------------------------------------------------------------------

    def inverse(
        self,
        state: np.ndarray,
        next_state: np.ndarray,
        *,
        match: str = "heading",
        next_speed: np.ndarray | None = None,
    ) -> InverseResult:
        """The (acceleration, steering) that takes ``state`` [B, 4] to ``next_state`` [B, 4].

        Acceleration is exact: ``a = (v' - v) / dt`` (``next_speed`` [B] overrides ``v'``).
        The forward step fixes the new position and heading by one number, the slip angle, so a
        step that a bicycle did not produce cannot match both. ``match`` picks which:

        * ``"heading"`` (default; the expert action of a state-only log):
          ``sin(beta) = (psi' - psi) * lr / (v dt)``, exact for any step the kernel produced.
        * ``"position"``: ``beta = atan2(y' - y, x' - x) - psi``, the direction that heads for the
          logged position (what a closed-loop replay of a foreign log wants).

        Then ``delta = atan(tan(beta) * (lf + lr) / lr)``.

        Below ``inverse_min_speed`` the motion says nothing about the steering: steering is 0
        and ``reachable`` is False where the heading or position still changed. Values beyond the
        limits (|a| too large, |delta| > max_steer, or |sin beta| > 1) are clipped to the limits and
        flagged ``reachable = False``; the forward step of the clipped action then lands as close
        as the limits allow in the matched quantity.
        """
        p = self.params
        state, next_state, raw_accel, accel = self._begin_inverse(
            match, state, next_state, next_speed
        )
        speed = state[..., 3]
        reachable = np.abs(accel - raw_accel) < 1e-9

        moving = np.abs(speed) >= max(p.inverse_min_speed, 1e-9)
        safe_speed = np.where(moving, speed, 1.0)
        if match == "heading":
            dpsi = (next_state[..., 2] - state[..., 2] + np.pi) % (2 * np.pi) - np.pi
            sin_beta = dpsi * p.lr / (safe_speed * p.dt)
            reachable &= ~moving | (np.abs(sin_beta) <= 1.0)
            beta = np.arcsin(np.clip(sin_beta, -1.0, 1.0))
            changed = np.abs(dpsi) > 1e-12
        else:
            dx = next_state[..., 0] - state[..., 0]
            dy = next_state[..., 1] - state[..., 1]
            beta = np.arctan2(dy, dx) - state[..., 2]
            if np.any(speed < 0):
                beta = np.where(speed < 0, beta + np.pi, beta)  # reversing: motion opposes heading
            beta = (beta + np.pi) % (2 * np.pi) - np.pi
            changed = np.hypot(dx, dy) > 1e-12
        beta_max = np.arctan(p.lr / (p.lf + p.lr) * np.tan(p.max_steer))
        reachable &= ~moving | (np.abs(beta) <= beta_max + 1e-12)
        beta = np.clip(beta, -beta_max, beta_max)
        steer = np.arctan(np.tan(beta) * (p.lf + p.lr) / p.lr)
        steer = np.clip(np.where(moving, steer, 0.0), -p.max_steer, p.max_steer)
        reachable &= moving | ~changed
        return InverseResult(acceleration=accel, steering=steer, reachable=reachable)


@dataclass(frozen=True, slots=True)
class UnicycleParams:
    """Parameters of :class:`Unicycle`.

    Attributes:
        dt: step [s].
        max_accel: largest acceleration [m/s^2]. max_brake: largest deceleration [m/s^2] (> 0).
        max_yaw_rate: largest yaw rate magnitude [rad/s].
        min_speed, max_speed: speed limits [m/s].
        action_accel: the normalised acceleration ±1 means ±action_accel [m/s^2].
        action_yaw_rate: the normalised yaw rate ±1 means ±action_yaw_rate [rad/s] (None:
            ``max_yaw_rate``).
    """

    dt: float = 0.1
    max_accel: float = 5.0
    max_brake: float = 8.0
    max_yaw_rate: float = 1.0
    min_speed: float = 0.0
    max_speed: float = 40.0
    action_accel: float = 5.0
    action_yaw_rate: float | None = None

    def __post_init__(self) -> None:
        for name in ("dt", "max_accel", "max_brake", "max_yaw_rate", "action_accel"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (np.isfinite(value) and value > 0):
                raise ConfigError(f"UnicycleParams: field {name!r} must be > 0, got {value!r}")
        if not self.min_speed < self.max_speed:
            raise ConfigError("UnicycleParams: need min_speed < max_speed")
        rate = self.action_yaw_rate
        if rate is not None and not (np.isfinite(rate) and 0 < rate <= self.max_yaw_rate):
            raise ConfigError(
                f"UnicycleParams: field 'action_yaw_rate' must be in (0, max_yaw_rate] or None, "
                f"got {rate!r}"
            )


class Unicycle(_EulerKernel[UnicycleParams]):
    """A unicycle (point-mass with heading) ego, the delta-heading model of Waymax-style
    simulators: physical action (acceleration [m/s^2], yaw rate [rad/s]), explicit Euler::

        x' = x + v cos(psi) dt,   y' = y + v sin(psi) dt,
        psi' = psi + omega dt,    v' = clip(v + a dt, v_min, v_max)

    with ``a`` and ``omega`` clipped to the limits. The inverse is exact for any step this
    kernel produced: ``a = (v' - v) / dt`` and ``omega = wrap(psi' - psi) / dt``. It has no
    compiled form: a task with it runs the NumPy path (and says so)."""

    _params_type = UnicycleParams

    @property
    def action_scale(self) -> tuple[float, float]:
        p = self.params
        return (
            float(p.action_accel),
            float(p.max_yaw_rate if p.action_yaw_rate is None else p.action_yaw_rate),
        )

    def scale_action(self, normalised: np.ndarray) -> np.ndarray:
        u = np.clip(np.asarray(normalised, np.float64), -1.0, 1.0)
        return u * np.asarray(self.action_scale)

    def normalise_action(self, physical: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(physical, np.float64) / np.asarray(self.action_scale), -1.0, 1.0)

    def forward(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        p = self.params
        state, action, accel, out = self._begin_forward(state, action)
        rate = np.clip(action[..., 1], -p.max_yaw_rate, p.max_yaw_rate)
        out[..., 0] = state[..., 0] + state[..., 3] * np.cos(state[..., 2]) * p.dt
        out[..., 1] = state[..., 1] + state[..., 3] * np.sin(state[..., 2]) * p.dt
        out[..., 2] = (state[..., 2] + rate * p.dt + np.pi) % (2 * np.pi) - np.pi
        out[..., 3] = self._new_speed(state[..., 3], accel)
        return out

    def inverse(
        self,
        state: np.ndarray,
        next_state: np.ndarray,
        *,
        match: str = "heading",
        next_speed: np.ndarray | None = None,
    ) -> InverseResult:
        """``match="heading"``: the yaw rate that reaches the next heading (exact for this
        kernel's own steps); ``"position"``: the yaw rate that turns towards the next
        position, which only the step after can reach (explicit Euler)."""
        p = self.params
        state, next_state, raw_accel, accel = self._begin_inverse(
            match, state, next_state, next_speed
        )
        if match == "heading":
            turn = next_state[..., 2] - state[..., 2]
        else:
            turn = (
                np.arctan2(next_state[..., 1] - state[..., 1], next_state[..., 0] - state[..., 0])
                - state[..., 2]
            )
        raw_rate = ((turn + np.pi) % (2 * np.pi) - np.pi) / p.dt
        rate = np.clip(raw_rate, -p.max_yaw_rate, p.max_yaw_rate)
        reachable = (np.abs(accel - raw_accel) < 1e-9) & (np.abs(rate - raw_rate) < 1e-9)
        return InverseResult(acceleration=accel, steering=rate, reachable=reachable)

    def track(
        self, state: np.ndarray, target: np.ndarray, following: np.ndarray, last: np.ndarray
    ) -> np.ndarray:
        """Turn to the logged heading of the next step and take its speed: the logged motion
        replays exactly where the log is a unicycle's (else within one step's error)."""
        return self.inverse(state, target, match="heading").action

    def compiled_params(self) -> None:
        """No compiled form: tasks with a unicycle run the NumPy path."""
        return None


# the built-in kernels in the one registry: saved layouts name them, with their parameters
KERNELS.register("KinematicBicycle", KinematicBicycle, builtin=True, params=BicycleParams)
KERNELS.register("Unicycle", Unicycle, builtin=True, params=UnicycleParams)
