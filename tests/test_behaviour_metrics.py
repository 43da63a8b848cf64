"""Behaviour beside the return (issue 32): episode length against the expert's, the game's own
points, and the share of the expert's actions a policy takes on the expert's states."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import expert_pairs
from emdp_drive.baselines.reference import ConstantVelocityPolicy, ExpertReplayPolicy
from emdp_drive.baselines.toy import kernel_log
from emdp_drive.errors import ConfigError
from emdp_drive.games import record_demonstrations
from emdp_drive.shaping import DivergenceTermination


class Constant:
    """Always the same action (a discrete index or a continuous vector)."""

    def __init__(self, action):
        self.action = np.asarray(action)

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs)
        if obs.ndim == 1:  # one env's observation
            return self.action, None
        return np.repeat(self.action[None], obs.shape[0], axis=0), None


class Lookup:
    """The expert's own action for each of the expert's observations (by row)."""

    def __init__(self, observations, actions):
        self.rows = {obs.tobytes(): a for obs, a in zip(observations, actions, strict=True)}

    def predict(self, obs, deterministic=True):
        return np.stack([self.rows[o.tobytes()] for o in np.asarray(obs)]), None


@pytest.fixture(scope="module")
def pong():
    recording = record_demonstrations("pong", n=3, max_len=120, seed=0)
    return tr.game_env("pong", recording, seed=0, obs="objects")


def test_pong_points_count_the_balls_met_and_expert_replay_meets_every_one(pong):
    base = pong.unwrapped
    pins = ev.evaluation_pins(pong)
    expert = ev.run_episodes(ExpertReplayPolicy(pong), pong, pins)
    hits = base.recording.unresponsive["p1_hit"]
    for result in expert:
        length = int(base.recording.lengths[result.episode])
        # the expert's replay meets every ball its own paddle returned, to the last step
        assert result.score == float(np.sum(hits[result.episode, 1:length]))
        assert result.length == result.expert_length == length - 1
    assert sum(r.score for r in expert) > 0
    idle = ev.run_episodes(ConstantVelocityPolicy(pong), pong, pins)
    assert all(r.score <= e.score for r, e in zip(idle, expert, strict=True))
    assert any(r.terminated and r.length < r.expert_length for r in idle)
    summary = ev.summarise(idle)
    assert summary["score"] < ev.summarise(expert)["score"]
    assert summary["length"] < summary["expert_length"]


def test_a_game_with_a_score_field_reports_its_rise():
    recording = record_demonstrations("assault", n=2, max_len=150, seed=1)
    env = tr.game_env("assault", recording, seed=0, obs="objects")
    base = env.unwrapped
    column = base.game.responsive_fields.index("score")
    results = ev.run_episodes(ExpertReplayPolicy(env), env, ev.evaluation_pins(env))
    for result in results:
        last = int(base.recording.lengths[result.episode]) - 1
        rise = base.recording.responsive[result.episode, last, column]
        rise -= base.recording.responsive[result.episode, 0, column]
        assert result.score == pytest.approx(float(rise))
    # a game without a score: NaN, and no "score" in the summary
    tennis = tr.game_env("tennis", record_demonstrations("tennis", n=1, max_len=40, seed=0))
    plain = ev.run_episodes(ConstantVelocityPolicy(tennis), tennis, ev.evaluation_pins(tennis))
    assert np.isnan(plain[0].score) and "score" not in ev.summarise(plain)


def test_game_action_agreement_maps_the_expert_set_to_the_agents(pong):
    observations, actions = expert_pairs(pong)
    mapping = pong.unwrapped.game.demo_to_agent(np.arange(3, dtype=np.int64))
    stay = int(pong.unwrapped.game.agent_actions.index("stay"))
    share = ev.action_agreement(Constant(stay), observations, actions, action_map=mapping)
    assert share == pytest.approx(float(np.mean(mapping[actions] == stay)))
    assert 0.0 < share < 1.0
    exact = Lookup(observations, mapping[actions])
    assert ev.action_agreement(exact, observations, actions, action_map=mapping) == 1.0


def test_continuous_action_agreement_is_within_a_tolerance_and_driving_lengths_are_kept():
    log, _ = kernel_log(num_vehicles=3, num_steps=40, seed=2)
    env = tr.driving_env(log, ego="all", seed=0)
    observations, actions = expert_pairs(env)
    assert ev.action_agreement(Lookup(observations, actions), observations, actions) == 1.0
    shifted = Lookup(observations, np.clip(actions + 0.2, -2, 2))
    assert ev.action_agreement(shifted, observations, actions) == 0.0
    assert ev.action_agreement(shifted, observations, actions, tolerance=0.25) == 1.0
    with pytest.raises(ConfigError, match="observations"):
        ev.action_agreement(shifted, observations[:3], actions)
    # a termination cuts the episode below the expert's length, in both rollouts
    ended = tr.driving_env(
        log, ego="all", seed=0, terminations=(DivergenceTermination(max_distance=0.5),)
    )
    pins = ev.evaluation_pins(ended)
    wild = Constant(np.array([1.0, 1.0], np.float32))
    for result in ev.run_episodes(wild, ended, pins):
        assert result.terminated and result.length < result.expert_length
    for result in ev.run_episodes(wild, env, pins, max_steps=10):
        assert result.length == result.expert_length == 10


def test_agreement_on_expert_states_matches_the_pairs_and_binds_stateful_policies():
    from emdp_drive.envs.task import DrivingTask

    log, _ = kernel_log(num_vehicles=3, num_steps=40, seed=2)
    env = tr.driving_env(log, ego="all", seed=0)
    observations, actions = expert_pairs(env)
    pins = ev.evaluation_pins(env)
    task = DrivingTask([log], ego="all", num_slots=len(pins), seed=0)
    # an observation-only policy: the same share as on expert_pairs' (observation, action) rows
    shifted = Lookup(
        observations, actions + np.where(np.arange(len(actions)) % 3 == 0, 0.5, 0)[:, None]
    )
    want = ev.action_agreement(shifted, observations, actions)
    assert 0.5 < want < 0.8
    assert ev.agreement_on_expert_states(shifted, task, pins) == pytest.approx(want)
    # a policy that reads the simulator: the expert's own action at each expert state
    assert ev.agreement_on_expert_states(ExpertReplayPolicy(task), task, pins) == 1.0
    assert ev.agreement_on_expert_states(ExpertReplayPolicy(task), task, pins, max_steps=5) == 1.0
    with pytest.raises(ConfigError, match="slots"):
        ev.agreement_on_expert_states(shifted, task, pins[:1])
