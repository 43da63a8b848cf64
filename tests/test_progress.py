"""emdp_drive._progress: the planned bar over a run's phases ends at its total, whatever the
phases did, and the PPO callback advances a caller's bar and leaves it open."""

from __future__ import annotations

import pytest

from emdp_drive import _progress
from emdp_drive._progress import Phase, PlannedBar


class RecordingBar:
    """A stand-in for tqdm: what the planned bar asked of it."""

    def __init__(self, **kwargs):
        self.total, self.n, self.closed = kwargs["total"], 0.0, False
        self.descriptions, self.lines = [], []

    def update(self, n):
        assert n > 0
        self.n += n

    def set_description(self, text, refresh=True):
        self.descriptions.append(text)

    def set_postfix(self, values=None, refresh=True):
        pass

    def write(self, text):
        self.lines.append(text)

    def close(self):
        self.closed = True


@pytest.fixture
def bars(monkeypatch):
    made = []
    monkeypatch.setattr(
        _progress, "progress_bar", lambda on, **kw: made.append(RecordingBar(**kw)) or made[-1]
    )
    return made


PHASES = [Phase("logs", 3, 1.0), Phase("PPO", 4096, 0.01), Phase("eval", 6, 0.5)]


def test_the_total_is_the_sum_of_the_phases_work_and_the_bar_reaches_it(bars):
    bar = PlannedBar(PHASES)
    (shown,) = bars
    assert bar.total == shown.total == pytest.approx(3 + 40.96 + 3)
    bar.start("logs")
    for _ in range(3):
        bar.update()
    assert shown.n == pytest.approx(3)
    bar.start("PPO")
    for _ in range(256):
        bar.update(16)  # what the PPO callback sends: num_envs per step
    assert shown.n == pytest.approx(3 + 40.96)
    bar.start("eval")
    bar.update(6)
    bar.close()
    assert shown.n == bar.total and shown.closed
    assert shown.descriptions == ["1/3 logs", "2/3 PPO", "3/3 eval"]
    assert bar.counted == {"logs": 3, "PPO": 4096, "eval": 6}
    assert set(bar.seconds) == {"logs", "PPO", "eval"}


def test_a_phase_never_passes_its_share_and_one_cut_short_is_filled(bars):
    bar = PlannedBar(PHASES)
    (shown,) = bars
    bar.start("logs")
    bar.update(10)  # more than planned: the bar stays within the phase
    assert shown.n == pytest.approx(3)
    bar.start("eval")  # PPO skipped: its share is filled, the ETA does not wait for it
    assert shown.n == pytest.approx(3 + 40.96)
    bar.update(2)
    assert shown.n == pytest.approx(3 + 40.96 + 1)
    bar.close()
    assert shown.n == bar.total


def test_a_bar_without_tqdm_still_counts_and_prints(capsys):
    bar = PlannedBar(PHASES, enabled=False)
    bar.start("logs")
    bar.write("hello")
    bar.update(3)
    assert bar.n == 3 and capsys.readouterr().out == "hello\n"
    bar.close()
    assert bar.n == bar.total


def test_phases_are_checked():
    with pytest.raises(ValueError, match="distinct"):
        PlannedBar([Phase("a", 1), Phase("a", 2)], enabled=False)
    with pytest.raises(ValueError, match="cost > 0"):
        PlannedBar([Phase("a", 1, 0.0)], enabled=False)
    with pytest.raises(ValueError, match="start a phase"):
        PlannedBar([Phase("a", 1)], enabled=False).update()


def test_the_ppo_callback_advances_a_callers_bar_and_leaves_it_open(bars):
    pytest.importorskip("stable_baselines3")
    from emdp_drive.baselines import training
    from emdp_drive.synthetic import lane_change_log

    bar = PlannedBar([Phase("PPO", 128, 0.5), Phase("after", 1)])
    bar.start("PPO")
    model = training.make_ppo(
        training.driving_vec_env(lane_change_log(seed=0, duration=8.0), 4),
        n_steps=16,
        batch_size=64,
    )
    model.learn(100, callback=[training.ProgressBar(bar=bar)])  # 100 asked: 2 rollouts of 64
    assert bar.counted["PPO"] == 128 == model.num_timesteps
    assert bars[0].n == pytest.approx(64) and not bars[0].closed  # the owner closes it
    bar.close()
    assert bars[0].closed
