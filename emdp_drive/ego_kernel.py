"""`KinematicBicycle`: the ego's responsive kernel, its exact inverse and its action spaces.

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

import numpy as np

from .errors import ConfigError

__all__ = ["META_ACTIONS", "BicycleParams", "InverseResult", "KinematicBicycle"]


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


@dataclass(frozen=True, slots=True)
class InverseResult:
    """The inverse kernel's answer for B transitions.

    Attributes:
        acceleration: ``[B]`` float64 [m/s^2], clipped to the limits.
        steering: ``[B]`` float64 [rad], clipped to the limits.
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


class KinematicBicycle:
    """The batched kinematic bicycle; see the module docstring for the equations.

    As a :class:`emdp_drive.core.Kernel`, :meth:`step` takes *physical* actions ``[B, 2]``; use
    :meth:`scale_action` to map normalised ``[-1, 1]^2`` actions first.
    """

    def __init__(self, params: BicycleParams | None = None) -> None:
        if params is not None and not isinstance(params, BicycleParams):
            raise ConfigError(
                f"KinematicBicycle: 'params' must be BicycleParams, got {type(params).__name__}"
            )
        self.params = params or BicycleParams()

    def __repr__(self) -> str:
        return f"KinematicBicycle({self.params})"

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
        state = np.asarray(state, np.float64)
        action = np.asarray(action, np.float64)
        accel = np.clip(action[..., 0], -p.max_brake, p.max_accel)
        steer = np.clip(action[..., 1], -p.max_steer, p.max_steer)
        x, y, heading, speed = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
        beta = np.arctan(p.lr / (p.lf + p.lr) * np.tan(steer))
        direction = heading + beta
        out = np.empty(np.broadcast_shapes(state.shape, action.shape[:-1] + (4,)), np.float64)
        out[..., 0] = x + speed * np.cos(direction) * p.dt
        out[..., 1] = y + speed * np.sin(direction) * p.dt
        new_heading = heading + speed / p.lr * np.sin(beta) * p.dt
        out[..., 2] = (new_heading + np.pi) % (2 * np.pi) - np.pi
        out[..., 3] = np.clip(speed + accel * p.dt, p.min_speed, p.max_speed)
        return out

    def step(
        self, responsive: np.ndarray, unresponsive: Mapping[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """The :class:`~emdp_drive.core.Kernel` interface: the ego ignores the replayed traffic."""
        return self.forward(responsive, action)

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
        if match not in ("heading", "position"):
            raise ConfigError(
                f"KinematicBicycle.inverse: 'match' must be 'heading' or 'position', got {match!r}"
            )
        p = self.params
        state = np.asarray(state, np.float64)
        next_state = np.asarray(next_state, np.float64)
        speed = state[..., 3]
        target_speed = (
            next_state[..., 3] if next_speed is None else np.asarray(next_speed, np.float64)
        )
        raw_accel = (target_speed - speed) / p.dt
        accel = np.clip(raw_accel, -p.max_brake, p.max_accel)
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
