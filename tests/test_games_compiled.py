"""The compiled (numba) game paths against their NumPy fallbacks: same pixels, same rollouts.

Each port's fused draw kernel, the compiled digit painter and the in-place frame-stack ring are
checked bit for bit against the pure-NumPy paths that run when numba is missing, on recorded
rollouts and on jittered states that push every object over the frame's edges.
"""

from __future__ import annotations

import numpy as np
import pytest
from _game_cases import GAME_NAMES, small_recording

from emdp_drive.games import _paint, make_game
from emdp_drive.games.render import Canvas
from emdp_drive.games.vec_env import GameVecEnv

pytestmark = pytest.mark.skipif(not _paint.AVAILABLE, reason="numba (the 'fast' extra) missing")


def _draw_both(game, responsive, unresponsive):
    frames = []
    for backend in ("numba", "numpy"):
        canvas = Canvas(len(responsive), backend=backend)
        game.draw(canvas, responsive, dict(unresponsive))
        frames.append(canvas.pixels.copy())
    return frames


def _jitter(array: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A copy of ``array`` with floats moved by up to ±60 units, ints redrawn in -5..1200 and
    bools redrawn: states off every edge of the frame, to exercise the clipping."""
    if array.dtype == bool:
        return rng.random(array.shape) < 0.5
    if array.dtype.kind in "iu":
        return rng.integers(-5, 1200, array.shape).astype(array.dtype)
    return array + rng.uniform(-60.0, 60.0, array.shape)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_compiled_draw_matches_numpy_on_rollout_states(name):
    recording = small_recording(name)
    game = make_game(name)
    demos = recording.to_demonstrations()
    rng = np.random.default_rng(1)
    episodes = np.repeat(np.arange(recording.num_episodes), 20)
    steps = rng.integers(0, recording.lengths[episodes])
    responsive = demos.responsive[episodes, steps]
    unresponsive = demos.gather_unresponsive(episodes, steps)
    compiled, numpy_frames = _draw_both(game, responsive, unresponsive)
    np.testing.assert_array_equal(compiled, numpy_frames)


@pytest.mark.parametrize("name", GAME_NAMES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_draw_matches_numpy_on_jittered_states(name, seed):
    recording = small_recording(name)
    game = make_game(name)
    demos = recording.to_demonstrations()
    rng = np.random.default_rng(seed)
    episodes = rng.integers(0, recording.num_episodes, 32)
    steps = rng.integers(0, recording.lengths[episodes])
    responsive = demos.responsive[episodes, steps]
    unresponsive = demos.gather_unresponsive(episodes, steps)
    responsive = _jitter(responsive, rng)
    unresponsive = {key: _jitter(value, rng) for key, value in unresponsive.items()}
    compiled, numpy_frames = _draw_both(game, responsive, unresponsive)
    np.testing.assert_array_equal(compiled, numpy_frames)


@pytest.mark.parametrize("seed", range(5))
def test_compiled_digits_match_numpy(seed):
    rng = np.random.default_rng(seed)
    batch, size = 6, 24
    numbers = rng.integers(-3, 20000, batch)
    numbers[:2] = [0, 7]
    x, y = (int(v) for v in rng.integers(-10, size, 2))
    num_digits, scale = int(rng.integers(1, 5)), int(rng.integers(1, 4))
    frames = []
    for backend in ("numba", "numpy"):
        canvas = Canvas(batch, size, backend=backend)
        canvas.clear(3)
        canvas.draw_digits(numbers, x, y, 200, num_digits=num_digits, scale=scale)
        canvas.draw_digits(numbers.astype(np.float64) / 3, x + 2, y + 3, 90)
        frames.append(canvas.pixels.copy())
    np.testing.assert_array_equal(frames[0], frames[1])


def _rollout(name, monkeypatch, compiled: bool, steps: int = 40):
    if not compiled:
        monkeypatch.setattr(_paint, "AVAILABLE", False)
    env = GameVecEnv(name, 8, small_recording(name), seed=5, frame_stack=3)
    assert env.task._canvases[0].compiled == compiled
    rng = np.random.default_rng(2)
    out = [env.reset()]
    for _ in range(steps):
        obs, rewards, dones, infos = env.step(rng.integers(0, env.action_space.n, 8))
        finals = [infos[i]["terminal_observation"] for i in np.flatnonzero(dones)]
        out += [obs, rewards, dones, *finals]
    monkeypatch.undo()
    return out


@pytest.mark.parametrize("name", GAME_NAMES)
def test_compiled_and_numpy_rollouts_are_identical(name, monkeypatch):
    compiled = _rollout(name, monkeypatch, compiled=True)
    fallback = _rollout(name, monkeypatch, compiled=False)
    assert len(compiled) == len(fallback)
    for left, right in zip(compiled, fallback, strict=True):
        np.testing.assert_array_equal(left, right)


def test_returned_observations_are_never_written_again():
    env = GameVecEnv("pong", 4, small_recording("pong"), seed=0)
    rng = np.random.default_rng(0)
    kept = [env.reset()]
    copies = [kept[0].copy()]
    for _ in range(30):
        obs, _, dones, infos = env.step(rng.integers(0, 5, 4))
        last = obs
        kept.append(obs)
        copies.append(obs.copy())
        for i in np.flatnonzero(dones):
            kept.append(infos[i]["terminal_observation"])
            copies.append(kept[-1].copy())
    for held, copy in zip(kept, copies, strict=True):
        np.testing.assert_array_equal(held, copy)
    # oldest frame first: each new stack is the previous one shifted by one frame
    obs, _, dones, _ = env.step(np.full(4, 2))
    fresh = ~dones
    np.testing.assert_array_equal(obs[fresh, :-1], last[fresh, 1:])


def test_canvas_out_buffer_is_drawn_in_place():
    ring = np.zeros((2, 3, 80, 80), np.uint8)
    canvas = Canvas(3, out=ring[1])
    canvas.fill_rects(0, 0, 5, 5, 9)
    assert canvas.pixels.base is ring or canvas.pixels.base is ring.base
    assert ring[1, :, :5, :5].min() == 9 and ring[0].max() == 0
    with pytest.raises(Exception, match="C-contiguous"):
        Canvas(3, out=ring[:, 0])


COMPILED_KERNELS = [n for n in ("pong", "surround", "assault", "carnival") if n in GAME_NAMES]


def _kernel_inputs(name, rng, jitter: bool):
    recording = small_recording(name)
    demos = recording.to_demonstrations()
    episodes = rng.integers(0, recording.num_episodes, 64)
    steps = rng.integers(0, recording.lengths[episodes])
    responsive = demos.responsive[episodes, steps]
    unresponsive = demos.gather_unresponsive(episodes, steps)
    if jitter:  # small moves keep the objects near each other, so hits and crashes happen
        responsive = responsive + rng.integers(-3, 4, responsive.shape)
        for key, value in unresponsive.items():
            if key == "row_phase":  # carnival: phases far outside one period, fractions too
                unresponsive[key] = value + rng.uniform(-300.0, 300.0, value.shape)
            elif value.dtype.kind == "f":
                unresponsive[key] = value + rng.integers(-3, 4, value.shape)
            elif value.dtype == bool:
                unresponsive[key] = value ^ (rng.random(value.shape) < 0.2)
    return responsive, unresponsive


@pytest.mark.parametrize("name", COMPILED_KERNELS)
@pytest.mark.parametrize("jitter", [False, True])
def test_compiled_kernel_matches_numpy(name, jitter, monkeypatch):
    game = make_game(name)
    rng = np.random.default_rng(11)
    for _ in range(20):
        responsive, unresponsive = _kernel_inputs(name, rng, jitter)
        action = rng.integers(0, len(game.agent_actions), len(responsive))
        compiled = game.step_responsive(responsive, dict(unresponsive), action)
        with monkeypatch.context() as patch:
            patch.setattr(_paint, "AVAILABLE", False)
            fallback = game.step_responsive(responsive, dict(unresponsive), action)
        np.testing.assert_array_equal(compiled, fallback)
        assert compiled.dtype == fallback.dtype == np.float64


_ROLLOUT_SCRIPT = """
import sys
if sys.argv[1] == "blocked":
    sys.modules["numba"] = None  # import numba raises ImportError: the "fast" extra missing
import hashlib
import numpy as np
from emdp_drive.games import _paint, available_games
from emdp_drive.games.vec_env import GameVecEnv
assert _paint.AVAILABLE == (sys.argv[1] != "blocked")
for name in available_games():
    env = GameVecEnv(name, 6, num_demos=2, max_len=60, seed=3)
    digest = hashlib.sha256(env.reset().tobytes())
    rng = np.random.default_rng(0)
    for _ in range(40):
        obs, rewards, dones, _ = env.step(rng.integers(0, env.action_space.n, 6))
        digest.update(obs.tobytes() + rewards.tobytes() + dones.tobytes())
    print(name, digest.hexdigest())
"""


def test_rollouts_without_numba_installed_match_the_compiled_ones():
    import subprocess
    import sys

    def run(mode):
        done = subprocess.run(
            [sys.executable, "-c", _ROLLOUT_SCRIPT, mode],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout.split()

    blocked = run("blocked")
    assert blocked == run("compiled")
    assert len(blocked) == 2 * len(GAME_NAMES)
