"""One registry for every extension point (``emdp_drive/registry.py``), persistence by registered
name (``layout.py``, below the trainers), and installed packages found through entry points.

Before (issue 28): a PPO model trained with a ``Unicycle`` saved, but ``emdp-drive eval`` failed
with "BicycleParams has no field 'action_yaw_rate'"; a user kernel failed at save with
AttributeError 'params'; ``emdp-drive info file.semi`` of a registered format exited 2 "unknown
log format" (the CLI saw no extension); a new game needed an edit of ``games/__init__.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
import zipfile
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from _plugins import PLUGINS, write_plugins, write_semi_log

import emdp_drive
from emdp_drive import registry
from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle, Unicycle, UnicycleParams
from emdp_drive.envs.compiled_terms import COMPILED_TERMS, compiled_role
from emdp_drive.envs.task import DrivingTask
from emdp_drive.errors import ConfigError
from emdp_drive.features import BUILTIN_FEATURES, EgoHistory, Follower
from emdp_drive.games import GAMES
from emdp_drive.layout import LAYOUT_MEMBER, SavedPolicy, TaskLayout, read_layout
from emdp_drive.log_replay import load_log
from emdp_drive.shaping import CollisionTermination, ProximityCost, state_log_distance

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "emdp_drive" / "suites" / "basic" / "suite.toml"
LOG = SUITE.parent / "cut_in.npz"
GOLDEN_V1 = Path(__file__).parent / "golden" / "layouts" / "v1_bicycle_residual.json"


# -- the registry itself ---------------------------------------------------------------------


def test_every_kind_is_one_registry_holding_its_built_ins():
    names = {kind: reg.names(builtin=True) for kind, reg in registry.KINDS.items()}
    assert {"npz", "csv", "sumo-fcd"} <= set(names["format"])
    assert names["kernel"] == ["KinematicBicycle", "Unicycle"]
    assert {"LogDistance", "ProximityCost", "CollisionTermination"} <= set(names["term"])
    assert names["feature"] == ["EgoHistory", "Follower"]
    assert {"pong", "breakout"} <= set(names["game"])
    assert {"residual", "plain"} <= set(names["policy"]) and names["model"] == [".pt"]
    # the old tables are views of it, not copies
    assert list(BUILTIN_FEATURES) == registry.FEATURES.names() and GAMES["pong"].__name__ == "Pong"
    assert set(COMPILED_TERMS) <= set(registry.TERMS.names(builtin=True))
    # the top-level package shows the extension points (and not its own helpers)
    for function in ("register_format", "register_kernel", "register_term", "register_feature"):
        assert getattr(emdp_drive, function) is getattr(registry, function)
        assert function in dir(emdp_drive)
    assert emdp_drive.register_game is registry.register_game
    assert "import_module" not in dir(emdp_drive) and "Any" not in dir(emdp_drive)


@dataclass(frozen=True)
class _Doubled:
    """A reward term of the tests: twice the log distance [m]."""

    weight: float = 2.0
    name: str = "doubled"

    def __call__(self, transition):
        diff = transition.responsive[:, :2] - transition.expert[:, :2]
        return -self.weight * np.hypot(diff[:, 0], diff[:, 1])


def test_registration_rules_name_the_field_and_the_fix():
    with pytest.raises(ConfigError, match="'KinematicBicycle' is built in.*another name"):
        registry.register_kernel("KinematicBicycle", Unicycle)
    with pytest.raises(ConfigError, match="'csv' is built in"):
        registry.register_format("csv", lambda p, **o: None, lambda p, h: False)
    with pytest.raises(ConfigError, match="callables"):
        registry.register_format("x", "not callable", lambda p, h: False)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="lower case"):
        registry.register_game("Catch", GAMES["pong"])
    with pytest.raises(ConfigError, match="expected the reward or termination term class"):
        registry.register_term("doubled", _Doubled())  # an instance, not the class

    class Opaque:  # parameters a saved model could not know
        def __init__(self, gain):
            self.gain = gain

        def __call__(self, transition):
            return np.zeros(len(transition.responsive))

    with pytest.raises(ConfigError, match="constructor takes arguments.*frozen dataclass"):
        registry.register_term("opaque", Opaque)
    with pytest.raises(ConfigError, match="lacks forward"):
        registry.register_kernel("opaque", Opaque)
    registry.register_term("doubled", _Doubled)
    try:
        assert registry.TERMS.get("doubled") is _Doubled
        assert registry.TERMS.origin("doubled") == f"registered by {__name__}"
        registry.register_term("doubled", _Doubled)  # again: your own name is replaced
        with pytest.raises(ConfigError, match=r"unknown term 'nope' \(registered: .*doubled"):
            registry.TERMS.get("nope")
    finally:
        registry.TERMS.unregister("doubled")
    assert "doubled" not in registry.TERMS
    with pytest.raises(ConfigError, match="built in and cannot be removed"):
        registry.TERMS.unregister("LogDistance")


def test_a_class_is_found_by_what_it_is_not_by_its_base():
    class MyDistance(type(state_log_distance())):
        pass

    assert registry.TERMS.name_of(type(state_log_distance())) == "LogDistance"
    assert registry.TERMS.name_of(MyDistance) is None  # so not the compiled log distance

    assert compiled_role(state_log_distance(), "reward") == "log"
    assert compiled_role(MyDistance(), "reward") is None


# -- persistence by registered name ----------------------------------------------------------


def test_a_layout_of_the_first_format_still_loads():
    """A ``TaskLayout/1`` file (written by the code before this registry, frozen here): the
    kernel is the bicycle, features and the residual policy are rebuilt by name."""
    data = json.loads(GOLDEN_V1.read_text())
    assert data["format"] == "emdp_drive.TaskLayout/1"
    layout = TaskLayout.from_dict(data, "old.zip")
    assert layout.kernel_name == "KinematicBicycle"
    assert layout.kernel == BicycleParams(lf=2.0, lr=2.2, max_steer=0.3, action_steer=0.2)
    kernel = layout.make_kernel(dt=0.05)
    assert type(kernel) is KinematicBicycle and kernel.params.dt == 0.05
    follower, history = layout.build_features()
    assert isinstance(follower, Follower) and follower.max_range == 60.0
    assert isinstance(history, EgoHistory) and history.lags == (0.5, 1.0)
    again = TaskLayout.from_dict(json.loads(json.dumps(layout.to_dict())))
    assert again == layout and layout.to_dict()["format"] == "emdp_drive.TaskLayout/2"
    with pytest.raises(ConfigError, match="saved without a registered class"):
        layout.build_terms()  # /1 files kept terms for the record only
    # a Unicycle model saved as /1 stored its own fields under 'kernel' ("BicycleParams has no
    # field 'action_yaw_rate'" before): read back as the unicycle it was
    unicycle = {**data, "kernel": asdict(UnicycleParams(max_yaw_rate=0.7)), "policy": None}
    old = TaskLayout.from_dict(unicycle, "uni.zip")
    assert old.kernel_name == "Unicycle" and old.kernel == UnicycleParams(max_yaw_rate=0.7)
    broken = {**data, "kernel": {**data["kernel"], "wheel": 1.0}}
    with pytest.raises(ConfigError, match="uni.zip: field 'kernel'.*no field 'wheel'"):
        TaskLayout.from_dict(broken, "uni.zip")

    class Network:  # a stand-in for the saved network
        def predict(self, observation, deterministic=True):
            return np.zeros((len(observation), 2), np.float32), None

    wrap = registry.POLICIES.get(layout.policy["kind"])  # the recipe's, loaded through the registry
    policy = wrap(Network(), layout, where="old.zip")
    action, _ = policy.predict(np.zeros((3, layout.observation_size), np.float32))
    assert action.shape == (3, 2) and np.isfinite(action).all()


def test_terms_kernels_and_features_are_stored_by_name_and_parameters(tmp_path):
    log = load_log(LOG)
    terms = (state_log_distance(), ProximityCost(weight=0.5))
    task = DrivingTask(
        log,
        kernel=Unicycle(UnicycleParams(dt=log.dt, max_yaw_rate=0.4)),
        reward_terms=terms,
        terminations=(CollisionTermination(),),
        features=(Follower(max_range=70.0),),
        backend="numpy",
    )
    layout = TaskLayout.from_task(task)
    record = layout.to_dict()
    assert record["kernel"] == {
        "name": "Unicycle",
        "params": asdict(UnicycleParams(dt=log.dt, max_yaw_rate=0.4)),
    }
    assert [t["kind"] for t in record["reward_terms"]] == ["LogDistance", "ProximityCost"]
    path = tmp_path / "layout.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(LAYOUT_MEMBER, json.dumps(record))
    back = read_layout(path)
    assert back == layout
    assert back.build_terms("reward") == terms
    assert back.build_terms("termination") == (CollisionTermination(),)
    assert type(back.make_kernel()) is Unicycle
    assert back.make_kernel(0.2).params == UnicycleParams(dt=0.2, max_yaw_rate=0.4)
    assert "kernel Unicycle (action ±1 = 5, 0.4)" in back.describe()


# -- a model trained on a Unicycle / on a user's kernel is scored by `emdp-drive eval` -------


@pytest.fixture
def built_tasks(monkeypatch):
    """Every DrivingTask the evaluation builds."""
    import emdp_drive.evaluation.runner as runner

    built = []

    class Spy(runner.DrivingTask):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            built.append(self)

    monkeypatch.setattr(runner, "DrivingTask", Spy)
    return built


def _train_and_save(path: Path, **task_kwargs) -> Path:
    import torch

    from emdp_drive.baselines import training as tr

    torch.set_num_threads(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "the NumPy path runs": kernels without compiled form
        venv = tr.driving_vec_env(LOG, 2, **task_kwargs)
        model = tr.make_ppo(venv, n_steps=32, batch_size=32)
        model.learn(128)
    return tr.save_model(model, path)


def _eval(model: Path, report: Path) -> int:
    from emdp_drive.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return main(
            ["eval", "--policy", str(model), "--suite", str(LOG), "--report", str(report)]
            + ["--no-progress", "--no-clips"]
        )


def test_a_unicycle_model_is_saved_and_scored_by_the_cli(tmp_path, built_tasks):
    dt = load_log(LOG).dt
    path = _train_and_save(
        tmp_path / "uni.zip", kernel=Unicycle(UnicycleParams(dt=dt, max_yaw_rate=0.5))
    )
    with zipfile.ZipFile(path) as archive:
        kernel = json.loads(archive.read(LAYOUT_MEMBER))["kernel"]
    assert kernel["name"] == "Unicycle" and kernel["params"]["max_yaw_rate"] == 0.5
    assert _eval(path, tmp_path / "report") in (0, 1)
    assert json.loads((tmp_path / "report" / "report.json").read_text())["policy"] == "uni.zip"
    scored = built_tasks[-1].kernel
    assert type(scored) is Unicycle and scored.params == UnicycleParams(dt=dt, max_yaw_rate=0.5)


@dataclass(frozen=True)
class DeltaKernel:
    """A user's kernel, its parameters its own fields: (speed change [m/s], heading change
    [rad]) per step."""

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
        unicycle = Unicycle(UnicycleParams(dt=self.dt, max_accel=50, max_brake=50))
        return unicycle.forward(state, np.asarray(action) / self.dt)

    def step(self, responsive, unresponsive, action):
        return self.forward(responsive, action)

    def inverse(self, state, next_state, *, match="heading", next_speed=None):
        result = Unicycle(UnicycleParams(dt=self.dt, max_accel=50, max_brake=50)).inverse(
            state, next_state, match=match, next_speed=next_speed
        )
        return replace(
            result, acceleration=result.acceleration * self.dt, steering=result.steering * self.dt
        )

    def track(self, state, target, following, last):
        return self.inverse(state, target).action

    def compiled_params(self):
        return None


def test_a_registered_user_kernel_is_saved_and_scored_by_the_cli(tmp_path, built_tasks):
    dt = load_log(LOG).dt
    with pytest.raises(ConfigError, match=r"DeltaKernel is not registered.*register_kernel"):
        _train_and_save(tmp_path / "before.zip", kernel=DeltaKernel(dt=dt))  # was AttributeError
    registry.register_kernel("DeltaKernel", DeltaKernel)
    try:
        path = _train_and_save(tmp_path / "delta.zip", kernel=DeltaKernel(dt=dt, max_dv=0.3))
        layout = read_layout(path)
        assert layout.kernel_name == "DeltaKernel" and layout.kernel == DeltaKernel(dt, 0.3)
        assert _eval(path, tmp_path / "report") in (0, 1)
        assert built_tasks[-1].kernel == DeltaKernel(dt=dt, max_dv=0.3)
    finally:
        registry.KERNELS.unregister("DeltaKernel")
    with pytest.raises(ConfigError, match="unknown kernel 'DeltaKernel'.*register_kernel"):
        read_layout(path)  # in a process that does not know it: named, with the fix


def test_a_model_format_and_a_policy_kind_of_your_own_load(tmp_path):
    """``load_policy`` (and so ``emdp-drive eval``) reads any registered model format and wraps
    a saved ``policy`` by its registered kind, without importing the trainers."""
    layout = TaskLayout.from_task(DrivingTask(load_log(LOG), backend="numpy"))
    layout = replace(layout, policy={"kind": "halved"})

    class Constant:
        def predict(self, observation, deterministic=True):
            return np.ones((len(observation), 2), np.float32), None

    class Halved:
        def __init__(self, model, layout, where):
            self.model, self.where = model, where

        def predict(self, observation, deterministic=True):
            action, _ = self.model.predict(observation)
            return 0.5 * action, None

    path = tmp_path / "model.const"
    path.write_text(json.dumps(layout.to_dict()))
    registry.register_model_format(
        ".const", lambda p: Constant(), lambda p: json.loads(Path(p).read_text()), "constant"
    )
    registry.register_policy("halved", Halved)
    try:
        policy = emdp_drive.layout.load_policy(path)
        assert isinstance(policy, SavedPolicy) and policy.task_layout == layout
        action, _ = policy.predict(np.zeros((2, layout.observation_size), np.float32))
        assert np.allclose(action, 0.5)
        assert _eval(path, tmp_path / "report") in (0, 1)
    finally:
        registry.MODELS.unregister(".const")
        registry.POLICIES.unregister("halved")
    with pytest.raises(ConfigError, match=r"expected an SB3 model \(.zip\) or a BC policy \(.pt\)"):
        emdp_drive.layout.load_policy(path)


# -- installed packages: entry points --------------------------------------------------------


def _run(args: list[str], cwd: Path, site: Path | None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    paths = [str(site)] if site is not None else []
    env["PYTHONPATH"] = os.pathsep.join([*paths, str(ROOT), env.get("PYTHONPATH", "")])
    env.pop("PYTEST_ADDOPTS", None)
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return write_plugins(tmp_path_factory.mktemp("site"))


def test_an_installed_format_is_read_by_the_cli(site, tmp_path):
    write_semi_log(tmp_path / "drive.semi")
    before = _run(["-m", "emdp_drive.cli", "info", "drive.semi"], tmp_path, None)
    assert before.returncode == 2 and "unknown log format" in before.stderr
    after = _run(["-m", "emdp_drive.cli", "info", "drive.semi"], tmp_path, site)
    assert after.returncode == 0, after.stderr
    assert "vehicles:       2" in after.stdout and "40 steps" in after.stdout
    listed = _run(["-m", "emdp_drive.cli", "info", "--extensions", "--json"], tmp_path, site)
    assert listed.returncode == 0, listed.stderr
    found = json.loads(listed.stdout)
    for module, (_source, group, line) in PLUGINS.items():
        kind = next(k for k, r in registry.KINDS.items() if r.group == group)
        name = line.split("=")[0].strip()
        assert f"package {module.replace('_', '-')} 0.1" in found[kind][name]


def test_installed_kernel_term_feature_and_game_are_found(site, tmp_path):
    """In a fresh process with the packages installed: ``gym.make`` finds the game; a model
    trained with the installed kernel, term and feature (looked up by name) saves, and
    ``emdp-drive eval`` in another process rebuilds that task and scores it."""
    script = textwrap.dedent(
        f"""
        import warnings
        import gymnasium as gym
        import emdp_drive
        from emdp_drive import registry
        from emdp_drive.baselines import training as tr
        from emdp_drive.layout import read_layout
        from emdp_drive.log_replay import load_log
        from emdp_drive.shaping import state_log_distance

        env = gym.make("emdp_drive/Plugincatch-v0", num_demos=2, max_len=30, obs="objects")
        observation, info = env.reset(seed=0)
        total, done = 0.0, False
        while not done:
            action = int(env.unwrapped.task.expert_action()[0])
            observation, reward, terminated, truncated, info = env.step(action)
            total, done = total + reward, terminated or truncated
        assert abs(total) < 1e-9, total  # the demonstrator's actions replay it exactly

        dt = load_log({str(LOG)!r}).dt
        kernel = registry.KERNELS.get("PluginDeltaKernel")(dt=dt, max_dv=0.4)
        term = registry.TERMS.get("PluginSpeedChange")(weight=0.2)
        feature = registry.FEATURES.get("PluginElapsed")(scale=20.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            venv = tr.driving_vec_env({str(LOG)!r}, 2, kernel=kernel, features=(feature,),
                                      reward_terms=(state_log_distance(), term))
            model = tr.make_ppo(venv, n_steps=32, batch_size=32)
            model.learn(64)
        path = tr.save_model(model, "plugin.zip")
        layout = read_layout(path)
        assert layout.make_kernel() == kernel, layout.kernel
        assert layout.build_features() == (feature,)
        assert layout.build_terms()[1] == term
        print("ok", layout.kernel_name)
        """
    )
    trained = _run(["-c", script], tmp_path, site)
    assert trained.returncode == 0, trained.stderr[-3000:]
    assert "ok PluginDeltaKernel" in trained.stdout
    args = ["-m", "emdp_drive.cli", "eval", "--policy", "plugin.zip", "--suite", str(LOG)]
    args += ["--report", "report", "--no-progress", "--no-clips"]
    missing = _run(args, tmp_path, None)  # without the packages: named, not a crash
    assert missing.returncode == 2 and "unknown kernel 'PluginDeltaKernel'" in missing.stderr
    scored = _run(args, tmp_path, site)
    assert scored.returncode in (0, 1), scored.stderr[-3000:]
    assert json.loads((tmp_path / "report" / "report.json").read_text())["policy"] == "plugin.zip"
