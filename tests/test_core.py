"""The generic stitching core: demonstrations, reset distribution, stitching, truncation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from emdp_drive.core import Demonstrations, LogDistance, StitchedSim, counter_uniform, slot_keys
from emdp_drive.errors import ConfigError


class ShiftKernel:
    """s_r' = s_r + action (responsive is 2-D)."""

    def step(self, responsive, unresponsive, action):
        return responsive + np.asarray(action, np.float64)


def make_demos(lengths=(5, 3, 8), num_objects=2, seed=0):
    rng = np.random.default_rng(seed)
    lengths = np.asarray(lengths)
    max_len = int(lengths.max())
    responsive = rng.normal(size=(len(lengths), max_len, 2))
    ball = rng.normal(size=(len(lengths), max_len, num_objects, 2))
    return Demonstrations(responsive=responsive, lengths=lengths, unresponsive={"ball": ball})


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"lengths": np.array([1, 4])}, "at least 2 steps"),
        ({"lengths": np.array([4, 9])}, "exceeds the padded length"),
        ({"lengths": np.array([4])}, "shape"),
        ({"unresponsive": {}}, "empty"),
        ({"unresponsive": {"ball": np.zeros((3, 8, 2)), "o": np.zeros((2, 8))}}, "leading axes"),
        ({"source": np.array([0, 5])}, "source"),
    ],
)
def test_demonstrations_reject_inconsistent_fields(kwargs, message):
    base = dict(
        responsive=np.zeros((2, 8, 2)),
        lengths=np.array([4, 8]),
        unresponsive={"ball": np.zeros((2, 8, 2)), "other": np.zeros((2, 8))},
    )
    base.update(kwargs)
    with pytest.raises(ConfigError, match=message):
        Demonstrations(**base)


def test_demonstrations_reject_nan_responsive():
    responsive = np.zeros((1, 4, 2))
    responsive[0, 3, 1] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        Demonstrations(
            responsive=responsive, lengths=np.array([4]), unresponsive={"u": np.zeros((1, 4))}
        )


def reference_rollout(demos, actions, episode, start):
    """Readable per-step reference of one slot: the eMDP of Sec. 4 written as a loop."""
    state = demos.responsive[episode, start].copy()
    t = start
    out = []
    for action in actions:
        state = state + action
        t += 1
        expert = demos.responsive[episode, t]
        reward = -np.linalg.norm(state - expert)
        replayed = demos.unresponsive["ball"][episode, t]
        done = t >= demos.lengths[episode] - 1
        out.append((state.copy(), reward, replayed.copy(), done))
        if done:
            break
    return out


def test_batched_step_matches_reference_loop():
    demos = make_demos()
    sim = StitchedSim(demos, ShiftKernel(), num_slots=6, seed=3)
    sim.reset()
    episodes, starts = sim.episode.copy(), sim.start.copy()
    rng = np.random.default_rng(1)
    actions = rng.normal(size=(10, 6, 2))
    expected = [reference_rollout(demos, actions[:, b], episodes[b], starts[b]) for b in range(6)]
    finished = np.zeros(6, bool)
    for k in range(10):
        result = sim.step(actions[k], active=~finished)
        for b in range(6):
            if finished[b]:
                assert result.reward[b] == 0.0 and not result.truncated[b]
                continue
            state, reward, replayed, done = expected[b][k]
            np.testing.assert_allclose(sim.responsive[b], state, rtol=0, atol=1e-12)
            np.testing.assert_allclose(result.reward[b], reward, rtol=1e-12)
            np.testing.assert_array_equal(sim.unresponsive["ball"][b], replayed)
            assert result.truncated[b] == done
        finished |= result.truncated
    assert finished.all()


def test_stitch_replays_unresponsive_exactly_whatever_the_actions():
    demos = make_demos(lengths=(30, 30))
    sim = StitchedSim(demos, ShiftKernel(), num_slots=4, seed=0)
    sim.reset()
    rng = np.random.default_rng(0)
    while not sim.needs_reset.all():
        active = ~sim.needs_reset
        sim.step(rng.normal(scale=100, size=(4, 2)), active=active)
        for b in np.flatnonzero(active):
            np.testing.assert_array_equal(
                sim.unresponsive["ball"][b],
                demos.unresponsive["ball"][sim.episode[b], sim.step_index[b]],
            )


def test_reset_is_uniform_over_episode_start_pairs():
    lengths = (4, 7, 2, 10)
    demos = make_demos(lengths=lengths)
    sim = StitchedSim(demos, ShiftKernel(), num_slots=4000, seed=11)
    counts = {}
    for _ in range(5):
        sim.reset()
        for e, t in zip(sim.episode, sim.start, strict=True):
            counts[(int(e), int(t))] = counts.get((int(e), int(t)), 0) + 1
    pairs = [(e, t) for e, n in enumerate(lengths) for t in range(n - 1)]
    assert set(counts) == set(pairs), "every pair with a step left, and only those, is drawn"
    observed = np.array([counts[p] for p in pairs])
    result = stats.chisquare(observed)
    assert result.pvalue > 1e-3, f"reset distribution not uniform: p = {result.pvalue}"


def test_reset_sets_expert_state_and_pinned_start():
    demos = make_demos()
    sim = StitchedSim(demos, ShiftKernel(), num_slots=2)
    sim.reset(episode=2, start=5)
    np.testing.assert_array_equal(sim.responsive, demos.responsive[[2, 2], [5, 5]])
    np.testing.assert_array_equal(sim.unresponsive["ball"][0], demos.unresponsive["ball"][2, 5])
    with pytest.raises(ConfigError, match="at least one step"):
        sim.reset(episode=1, start=2)  # episode 1 has 3 steps: last start is 1


def test_truncates_at_last_step_and_requires_reset():
    demos = make_demos(lengths=(3, 3, 3))
    sim = StitchedSim(demos, ShiftKernel(), num_slots=1)
    sim.reset(episode=0, start=0)
    assert not sim.step(np.zeros((1, 2))).truncated[0]
    assert sim.step(np.zeros((1, 2))).truncated[0]
    with pytest.raises(ConfigError, match="reset"):
        sim.step(np.zeros((1, 2)))
    sim.reset(np.array([True]))
    sim.step(np.zeros((1, 2)))


def test_per_slot_reset_by_mask_leaves_other_slots():
    demos = make_demos(lengths=(20, 20))
    sim = StitchedSim(demos, ShiftKernel(), num_slots=3, seed=5)
    sim.reset(episode=0, start=0)
    sim.step(np.ones((3, 2)))
    before = sim.responsive.copy()
    sim.reset(np.array([False, True, False]))
    np.testing.assert_array_equal(sim.responsive[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(sim.responsive[1], demos.responsive[sim.episode[1], sim.start[1]])


class Flag:
    name = "far"

    def __call__(self, transition):
        return np.abs(transition.responsive[:, 0]) > 5


class Bonus:
    name = "bonus"

    def __call__(self, transition):
        return np.full(transition.responsive.shape[0], 0.5)


@pytest.mark.parametrize("rule", ["last", "held"])
def test_terms_are_named_summed_and_terminate(rule):
    demos = make_demos(lengths=(10, 10))
    sim = StitchedSim(
        demos,
        ShiftKernel(),
        num_slots=2,
        reward_terms=(LogDistance(), Bonus()),
        termination_terms=(Flag(),),
        penalize_termination=rule,
    )
    sim.reset(episode=0, start=0)
    result = sim.step(np.array([[100.0, 0.0], [0.0, 0.0]]))
    step_reward = result.reward_terms["log_distance"] + 0.5
    assert result.termination_terms["far"].tolist() == [True, False]
    assert result.terminated.tolist() == [True, False]
    # the terminated slot pays for each of the 8 steps it skipped (10 - 1 - 1): "last" its last
    # reward; "held" its held state's distance to the expert at that step and the bonus again
    held = sim.responsive[0]
    future = demos.responsive[0, 2:10]
    if rule == "last":
        expected = 8 * step_reward[0]
    else:
        expected = -np.linalg.norm(future - held, axis=1).sum() + 8 * 0.5
    np.testing.assert_allclose(result.reward_terms["termination_penalty"], [expected, 0])
    np.testing.assert_allclose(result.reward, [step_reward[0] + expected, step_reward[1]])
    plain = StitchedSim(
        demos,
        ShiftKernel(),
        num_slots=2,
        reward_terms=(LogDistance(), Bonus()),
        termination_terms=(Flag(),),
        penalize_termination=False,
    )
    plain.reset(episode=0, start=0)
    unpenalised = plain.step(np.array([[100.0, 0.0], [0.0, 0.0]]))
    np.testing.assert_allclose(unpenalised.reward, step_reward)
    assert "termination_penalty" not in unpenalised.reward_terms
    with pytest.raises(ConfigError, match="unique"):
        StitchedSim(demos, ShiftKernel(), reward_terms=(Bonus(), Bonus()))
    with pytest.raises(ConfigError, match="penalize_termination"):
        StitchedSim(demos, ShiftKernel(), termination_terms=(Flag(),), penalize_termination="all")


class EndsAt:
    """Terminates every slot once it reaches step ``k`` (wherever it is)."""

    name = "ends"

    def __init__(self, sim_ref, k):
        self.sim_ref, self.k = sim_ref, k

    def __call__(self, transition):
        return self.sim_ref[0].step_index >= self.k


@pytest.mark.parametrize("k", [1, 3, 6])
def test_held_penalty_ending_early_near_an_expert_who_moves_away_pays_as_holding_still(k):
    # the expert stands at 0 until step k, then drives away along +x at 1 m per step
    length = 12
    path = np.zeros((1, length, 2))
    path[0, k + 1 :, 0] = np.arange(1, length - k)
    demos = Demonstrations(
        responsive=path, lengths=np.array([length]), unresponsive={"o": np.zeros((1, length, 1))}
    )
    ref = []
    ending = StitchedSim(demos, ShiftKernel(), termination_terms=(EndsAt(ref, k),))
    ref.append(ending)
    holding = StitchedSim(demos, ShiftKernel())
    returns = []
    for sim in (ending, holding):
        sim.reset(episode=0, start=0)
        total = 0.0
        for _ in range(length - 1):
            result = sim.step(np.zeros((1, 2)))  # stand still at 0
            total += float(result.reward[0])
            if result.terminated[0]:
                break
        returns.append(total)
    assert ending.step_index[0] == k  # it did end early
    assert returns[0] <= returns[1] + 1e-9  # ending early never pays
    assert returns[1] < 0  # the expert left: holding still costs something
    np.testing.assert_allclose(returns[0], returns[1])  # held state = holding still
    # the "last" rule is the one this can game: ending at k, next to the expert, costs ~0
    last = StitchedSim(
        demos, ShiftKernel(), termination_terms=(EndsAt(ref, k),), penalize_termination="last"
    )
    ref[0] = last
    last.reset(episode=0, start=0)
    gamed = sum(float(last.step(np.zeros((1, 2))).reward[0]) for _ in range(k))
    assert gamed > returns[1]


def test_log_distance_weights_and_angles():
    term = LogDistance(weights=(1.0, 0.0, 2.0), angular=(False, False, True))
    simulated = np.array([[3.0, 100.0, np.pi - 0.1]])
    expert = np.array([[0.0, 0.0, -np.pi + 0.1]])
    # angle difference wraps to -0.2 rad, weighted by 2
    np.testing.assert_allclose(term.distance(simulated, expert), [np.hypot(3.0, 0.4)])
    with pytest.raises(ConfigError):
        LogDistance(weights=(-1.0,))


def test_same_seed_same_rollout_bit_for_bit():
    demos = make_demos(lengths=(12, 9, 15))

    def rollout(seed):
        sim = StitchedSim(demos, ShiftKernel(), num_slots=5, seed=seed)
        sim.reset()
        rng = np.random.default_rng(0)
        trace = []
        for _ in range(40):
            result = sim.step(rng.normal(size=(5, 2)))
            trace.append((sim.responsive.copy(), result.reward.copy(), sim.episode.copy()))
            sim.reset(result.terminated | result.truncated)
        return trace

    a, b, c = rollout(7), rollout(7), rollout(8)
    for (ra, wa, ea), (rb, wb, eb) in zip(a, b, strict=True):
        assert ra.tobytes() == rb.tobytes() and wa.tobytes() == wb.tobytes() and (ea == eb).all()
    assert any(not np.array_equal(x[2], y[2]) for x, y in zip(a, c, strict=True))


def test_slot_streams_do_not_depend_on_batch_size():
    keys8, keys3 = slot_keys(42, 8), slot_keys(42, 3)
    np.testing.assert_array_equal(keys8[:3], keys3)
    draws = counter_uniform(keys8, np.arange(8, dtype=np.uint64))
    assert np.all((draws >= 0) & (draws < 1)) and len(set(draws.tolist())) == 8


def test_self_index_hides_the_responsive_object_in_a_shared_source():
    valid = np.ones((1, 5, 3), bool)
    demos = Demonstrations(
        responsive=np.zeros((2, 5, 2)),
        lengths=np.array([5, 5]),
        unresponsive={"valid": valid, "x": np.zeros((1, 5, 3))},
        source=np.array([0, 0]),
        self_index=np.array([0, 2]),
    )
    out = demos.gather_unresponsive(np.array([0, 1]), np.array([1, 3]))
    assert out["valid"].tolist() == [[False, True, True], [True, True, False]]
    assert valid.all(), "the stored demonstration is never modified"


def test_log_distance_skips_zero_weights_without_changing_the_value():
    rng = np.random.default_rng(0)
    simulated = rng.normal(size=(64, 40)) * 10
    expert = rng.normal(size=(64, 40)) * 10
    weights = np.zeros(40)
    weights[[0, 3, 7, 39]] = [1.0, 0.5, 2.0, 1.0]
    angular = np.zeros(40, bool)
    angular[[7, 8]] = True  # one weighted angle, one ignored
    term = LogDistance(weights=tuple(weights), angular=tuple(angular))
    diff = simulated - expert
    diff[:, angular] = (diff[:, angular] + np.pi) % (2 * np.pi) - np.pi
    expected = np.sqrt(((diff * weights) ** 2).sum(axis=1))
    before = simulated.copy()
    np.testing.assert_allclose(term.distance(simulated, expert), expected, rtol=1e-13)
    np.testing.assert_array_equal(simulated, before)  # the inputs are not modified
