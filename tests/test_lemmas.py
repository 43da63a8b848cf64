"""Lemmas 6.1 and 6.2 of the paper, numerically, on a small game eMDP in the BC regime (γ = 0).

The one-step rewards ``r(s, a)`` come from the eMDP itself: every action is tried from the same
pinned state (episode, step) of Pong's recorded games; the simulation is deterministic, so the
table is exact. Then

* **Lemma 6.1**: the optimum of the entropy-regularised objective at γ = 0,
  ``max_pi E_a~pi [r(s, a)] + tau H(pi(. | s))``, is ``softmax(r(s, .) / tau)``. A tabular
  softmax policy trained by REINFORCE on rewards *sampled from the eMDP* (not read from the
  table) must end there;
* **Lemma 6.2**: behaviour cloning over the tau-bounded policies
  ``Pi_tau = {pi : pi(a | s) >= tau}`` with a coherent training set (one demonstrated action
  per state) puts ``1 - (|A| - 1) tau`` on the demonstrated action and ``tau`` on each other one.
  A tabular policy ``tau + (1 - |A| tau) softmax(theta)`` (always in Pi_tau) trained by maximum
  likelihood on the demonstrator's actions must end there.

The two optima differ: where two actions have nearly the same one-step effect, the eMDP solution
spreads its mass over both, while BC puts all it can on the one the demonstrator took.
"""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.games import make_game
from emdp_drive.games.task import make_sim

GAME = "pong"
STATES = [(0, 20), (1, 55), (2, 90), (3, 130), (4, 170), (5, 210), (6, 250), (7, 300)]
"""(episode, step) pairs: the handful of states of the test."""


@pytest.fixture(scope="module")
def emdp():
    game = make_game(GAME)
    recording = game.play(8, 320, seed=4)
    demos = recording.to_demonstrations()
    num_actions = len(game.agent_actions)
    episodes = np.array([e for e, _ in STATES])
    steps = np.array([t for _, t in STATES])
    sim = make_sim(game, demos, num_slots=len(STATES) * num_actions, seed=0)
    expert = game.demo_to_agent(recording.demo_actions[episodes, steps])
    return game, sim, episodes, steps, num_actions, expert


def one_step_rewards(sim, episodes, steps, actions) -> np.ndarray:
    """``r(s, a)`` for ``actions`` [S, K]: each of the S states pinned K times, one step each."""
    count = actions.shape[1]
    sim.reset(episode=np.repeat(episodes, count), start=np.repeat(steps, count))
    return sim.step(actions.reshape(-1)).reward.reshape(actions.shape)


@pytest.fixture(scope="module")
def table(emdp):
    _, sim, episodes, steps, num_actions, _ = emdp
    every = np.tile(np.arange(num_actions), (len(STATES), 1))
    rewards = one_step_rewards(sim, episodes, steps, every)
    again = one_step_rewards(sim, episodes, steps, every)
    np.testing.assert_array_equal(rewards, again)  # deterministic: the table is exact
    return rewards


def softmax(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def test_the_expert_action_is_the_greedy_one(emdp, table):
    # r = -distance to the expert's next state: the demonstrated action reaches it (r = 0)
    *_, expert = emdp
    np.testing.assert_array_equal(table[np.arange(len(STATES)), expert], 0.0)
    assert np.all(table <= 0.0)
    assert np.all(np.sort(table, axis=1)[:, -2] < 0.0)  # and is the only one that does


def train_soft_policy(emdp, tau: float, iterations: int, samples: int, seed: int) -> np.ndarray:
    """REINFORCE with an entropy bonus at γ = 0 on a tabular softmax policy ``[S, A]``; the
    rewards of the sampled actions come from stepping the eMDP."""
    _, sim, episodes, steps, num_actions, _ = emdp
    rng = np.random.default_rng(seed)
    logits = np.zeros((len(STATES), num_actions))
    one_hot = np.eye(num_actions)
    for k in range(iterations):
        policy = softmax(logits)
        # inverse-CDF sampling of `samples` actions per state
        draws = rng.random((len(STATES), samples, 1))
        actions = (draws > np.cumsum(policy, axis=1)[:, None, :]).sum(axis=2)
        actions = np.minimum(actions, num_actions - 1)
        chunks = [
            one_step_rewards(sim, episodes, steps, actions[:, i : i + num_actions])
            for i in range(0, samples, num_actions)
        ]
        rewards = np.concatenate(chunks, axis=1)
        soft = rewards - tau * np.log(np.take_along_axis(policy, actions, axis=1))
        advantage = soft - soft.mean(axis=1, keepdims=True)
        # grad log pi(a) = onehot(a) - pi for a softmax over logits
        score = one_hot[actions] - policy[:, None, :]
        gradient = (advantage[..., None] * score).mean(axis=1)
        logits += (2.0 / (1.0 + k / 200.0)) * gradient / tau
    return softmax(logits)


def test_lemma_6_1_entropy_regularised_optimum_is_softmax_of_rewards(emdp, table):
    tau = 2.0  # [reward units]: one paddle speed step costs 3.1 here, so the optimum is mixed
    expected = softmax(table / tau)
    assert expected.max(axis=1).min() < 0.9, "a state with a mixed optimum keeps the test sharp"
    trained = train_soft_policy(emdp, tau, iterations=600, samples=40, seed=0)
    # at the optimum r(s, a) - tau log pi(a | s) is the same for every action, so the sampled
    # gradient vanishes there and the iterates settle (measured error: 6e-5)
    np.testing.assert_allclose(trained, expected, atol=1e-3)
    # the same policy at another temperature is a different one (the check can fail)
    assert np.abs(trained - softmax(table / (3 * tau))).max() > 0.1


def train_bounded_bc(expert: np.ndarray, num_actions: int, tau: float, steps: int) -> np.ndarray:
    """Maximum likelihood of the demonstrated actions over Pi_tau: pi = tau + (1 - |A| tau)
    softmax(theta), gradient ascent on sum_s log pi(y(s) | s)."""
    theta = np.zeros((len(expert), num_actions))
    rows = np.arange(len(expert))
    free = 1.0 - num_actions * tau
    for _ in range(steps):
        q = softmax(theta)
        pi = tau + free * q
        # d log pi_y / d theta = free * q_y (onehot_y - q) / pi_y
        grad = -free * q[rows, expert][:, None] * q / pi[rows, expert][:, None]
        grad[rows, expert] += free * q[rows, expert] / pi[rows, expert]
        theta += 5.0 * grad
    return tau + free * softmax(theta)


def test_lemma_6_2_bc_optimum_over_tau_bounded_policies(emdp, table):
    *_, num_actions, expert = emdp
    tau = 0.05
    trained = train_bounded_bc(expert, num_actions, tau, steps=4000)
    expected = np.full((len(STATES), num_actions), tau)
    expected[np.arange(len(STATES)), expert] = 1.0 - (num_actions - 1) * tau
    np.testing.assert_allclose(trained, expected, atol=2e-3)
    assert np.all(trained >= tau - 1e-12)
    np.testing.assert_allclose(trained.sum(axis=1), 1.0)
    # BC's optimum ignores the rewards: it is not the eMDP's softmax optimum at any temperature
    # the states share, e.g. it gives the second-best action no more than the worst one
    soft = softmax(table / 2.0)
    assert np.abs(trained - soft).max() > 0.1
    second = np.argsort(table, axis=1)[:, -2]
    worst = np.argmin(table, axis=1)
    rows = np.arange(len(STATES))
    np.testing.assert_allclose(trained[rows, second], trained[rows, worst], atol=2e-3)
    assert np.all(soft[rows, second] > soft[rows, worst])
