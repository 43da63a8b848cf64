"""Five tiny installed packages, one per extension kind, for tests/test_registry.py.

Each is a module plus a ``<name>-0.1.dist-info/`` folder (``METADATA`` and ``entry_points.txt``):
what ``pip install`` leaves in ``site-packages``, so putting the folder on ``sys.path`` (or
``PYTHONPATH``) installs them for :mod:`importlib.metadata` without pip.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

FORMAT = '''
"""A log format: 'semi' files, ``time_s;car;east_m;north_m;yaw_rad;speed_mps`` rows."""
import numpy as np

from emdp_drive.log_replay import DrivingLog


def sniff(path, head):
    return head.startswith(b"time_s;car;")


def read(path, **options):
    data = np.genfromtxt(path, delimiter=";", names=True, dtype=None, encoding="utf-8")
    times = np.unique(data["time_s"])
    ids = sorted(set(data["car"].tolist()))
    shape = (len(times), len(ids))
    fields = {k: np.zeros(shape) for k in ("x", "y", "heading", "speed")}
    row = np.searchsorted(times, data["time_s"])
    col = np.searchsorted(ids, data["car"])
    for key, column in (("x", "east_m"), ("y", "north_m"), ("heading", "yaw_rad"),
                        ("speed", "speed_mps")):
        fields[key][row, col] = data[column]
    valid = np.zeros(shape, bool)
    valid[row, col] = True
    return DrivingLog.create(
        dt=float(times[1] - times[0]), ids=ids, valid=valid, t0=float(times[0]),
        length=np.full(shape, 4.5), width=np.full(shape, 1.8), **fields,
    )
'''

KERNEL = '''
"""An ego kernel: speed and heading changes per step, its parameters its own fields."""
from dataclasses import dataclass

import numpy as np

from emdp_drive.ego_kernel import InverseResult


@dataclass(frozen=True)
class PluginDeltaKernel:
    dt: float = 0.1
    max_dv: float = 0.5
    max_dpsi: float = 0.1

    @property
    def action_scale(self):
        return (self.max_dv, self.max_dpsi)

    def scale_action(self, normalised):
        return np.clip(np.asarray(normalised, float), -1, 1) * np.asarray(self.action_scale)

    def normalise_action(self, physical):
        return np.clip(np.asarray(physical, float) / np.asarray(self.action_scale), -1, 1)

    def forward(self, state, action):
        state, action = np.asarray(state, float), np.asarray(action, float)
        heading = state[..., 2] + np.clip(action[..., 1], -self.max_dpsi, self.max_dpsi)
        speed = np.maximum(state[..., 3] + np.clip(action[..., 0], -self.max_dv, self.max_dv), 0)
        return np.stack([state[..., 0] + speed * np.cos(heading) * self.dt,
                         state[..., 1] + speed * np.sin(heading) * self.dt,
                         (heading + np.pi) % (2 * np.pi) - np.pi, speed], -1)

    def step(self, responsive, unresponsive, action):
        return self.forward(responsive, action)

    def inverse(self, state, next_state, *, match="heading", next_speed=None):
        turn = (next_state[..., 2] - state[..., 2] + np.pi) % (2 * np.pi) - np.pi
        dv = next_state[..., 3] - state[..., 3]
        a, s = np.clip(dv, -self.max_dv, self.max_dv), np.clip(turn, -self.max_dpsi, self.max_dpsi)
        return InverseResult(acceleration=a, steering=s, reachable=(a == dv) & (s == turn))

    def track(self, state, target, following, last):
        return self.inverse(state, target).action

    def compiled_params(self):
        return None
'''

TERM = '''
"""A reward term: -weight * |speed change| per step [m/s]."""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PluginSpeedChange:
    weight: float = 0.1
    name: str = "plugin_speed_change"

    def __call__(self, transition):
        return -self.weight * np.abs(transition.responsive[:, 3] - transition.previous[:, 3])
'''

FEATURE = '''
"""An observation feature: seconds since the log started / scale."""
from dataclasses import dataclass


@dataclass(frozen=True)
class PluginElapsed:
    scale: float = 30.0
    name: str = "plugin_elapsed"
    size: int = 1

    def __call__(self, inputs):
        return (inputs.log_time / self.scale)[:, None]
'''

GAME = '''
"""A game port: 'catch', player 1 moves a paddle; the ball's column is replayed."""
import numpy as np

from emdp_drive.games.base import GamePort, GameRecording


class PluginCatch(GamePort):
    name = "plugincatch"
    agent_actions = ("NOOP", "LEFT", "RIGHT")
    demo_actions = ("NOOP", "LEFT", "RIGHT")
    responsive_fields = ("paddle_x",)
    distance_weights = (1.0,)

    def play(self, num_games, max_len, seed):
        rng = np.random.default_rng(seed)
        ball = np.clip(rng.uniform(5, 75, (num_games, 1))
                       + np.cumsum(rng.normal(0, 1, (num_games, max_len)), axis=1), 0, 79)
        paddle = np.zeros((num_games, max_len, 1))
        actions = np.zeros((num_games, max_len), np.int64)
        paddle[:, 0, 0] = 40.0
        for t in range(max_len - 1):
            gap = ball[:, t] - paddle[:, t, 0]
            actions[:, t] = np.where(gap > 1, 2, np.where(gap < -1, 1, 0))
            paddle[:, t + 1] = self.step_responsive(paddle[:, t], {}, actions[:, t])
        return GameRecording(game=self.name, responsive=paddle, unresponsive={"ball_x": ball},
                             lengths=np.full(num_games, max_len), demo_actions=actions[:, :-1],
                             seed=seed)

    def step_responsive(self, responsive, unresponsive, action):
        action = self.check_agent_action(action)
        move = np.where(action == 2, 2.0, np.where(action == 1, -2.0, 0.0))
        return np.clip(responsive + move[:, None], 0.0, 79.0)

    def demo_to_agent(self, demo_action):
        return np.asarray(demo_action, np.int64)

    def draw(self, canvas, responsive, unresponsive):
        canvas.pixels[:] = 0

    def object_features(self, responsive, unresponsive):
        paddle = responsive[:, 0] / 40.0 - 1.0
        ball = np.asarray(unresponsive["ball_x"]) / 40.0 - 1.0
        return np.stack([paddle, ball], -1).astype(np.float32)
'''

PLUGINS = {
    # module: (source, entry-point group, entry-point line)
    "emdp_format_plugin": (FORMAT, "emdp_drive.formats", "semi = emdp_format_plugin"),
    "emdp_kernel_plugin": (
        KERNEL,
        "emdp_drive.kernels",
        "PluginDeltaKernel = emdp_kernel_plugin:PluginDeltaKernel",
    ),
    "emdp_term_plugin": (
        TERM,
        "emdp_drive.terms",
        "PluginSpeedChange = emdp_term_plugin:PluginSpeedChange",
    ),
    "emdp_feature_plugin": (
        FEATURE,
        "emdp_drive.features",
        "PluginElapsed = emdp_feature_plugin:PluginElapsed",
    ),
    "emdp_game_plugin": (GAME, "emdp_drive.games", "plugincatch = emdp_game_plugin:PluginCatch"),
}


def write_plugins(site: Path) -> Path:
    """Write the five packages into ``site`` (made if missing); returns ``site``."""
    site.mkdir(parents=True, exist_ok=True)
    for module, (source, group, line) in PLUGINS.items():
        (site / f"{module}.py").write_text(textwrap.dedent(source))
        dist = site / f"{module}-0.1.dist-info"
        dist.mkdir(exist_ok=True)
        name = module.replace("_", "-")
        (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
        (dist / "entry_points.txt").write_text(f"[{group}]\n{line}\n")
    return site


def write_semi_log(path: Path, steps: int = 40) -> Path:
    """A small log in the 'semi' format: an ego at 10 m/s and a leader at 9 m/s, 0.1 s steps."""
    rows = ["time_s;car;east_m;north_m;yaw_rad;speed_mps"]
    for step in range(steps):
        t = 0.1 * step
        rows.append(f"{t:.1f};ego;{10 * t:.3f};0;0;10")
        rows.append(f"{t:.1f};lead;{30 + 9 * t:.3f};0;0;9")
    path.write_text("\n".join(rows) + "\n")
    return path
