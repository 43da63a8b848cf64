"""Closed-loop evaluation in live SUMO: the policy drives the ego inside the SUMO run that
produced a log, and every other vehicle is driven by SUMO's own models, so it reacts to the ego.

The eMDP (:mod:`emdp_drive.evaluation`) replays everyone but the ego as logged; here nobody is
replayed. :func:`evaluate_live` reruns each scenario's SUMO simulation (same network, routes,
step and seed, read from the log's metadata that :func:`~emdp_drive.sources.sumo.record_sumo`
writes) up to the scenario's start, then hands the ego to the policy:

* at every step the policy sees the observation :func:`emdp_drive.observation.observe` builds
  from SUMO's live poses (the same NumPy code the eMDP's NumPy path runs), its action goes
  through the task's scaling and the kernel's ``step`` (the ego kernel of the eMDP), and the
  new pose is written into SUMO with ``vehicle.moveToXY(..., keepRoute=2)`` (any position, the
  route kept), box centre and heading turned back into SUMO's front bumper and compass angle
  (:func:`~emdp_drive.sources.sumo_fcd.centre_to_sumo`); the ego's speed and lane-change modes
  are 0, so SUMO never corrects it, and SUMO reads its speed from the distance moved;
* SUMO advances one step; the other vehicles' poses are read back
  (:func:`~emdp_drive.sources.sumo_fcd.sumo_to_centre`) in the log's column order (the
  eMDP's layout: the ego's own column is never valid), vehicles unknown to the log appended;
* the metrics are :func:`emdp_drive.evaluation.metrics.compute_metrics` on that rollout: ADE/FDE against
  the *logged* ego, collisions, TTC and gaps against the *live* traffic, off-road on the log's
  road, progress along the logged path. Results are :class:`~emdp_drive.evaluation.Report` s,
  so ``emdp_drive.cli.eval.write_report`` writes them like the eMDP's.

One SUMO per process (libsumo's rule): every scenario runs in a fresh ``spawn`` child that
the kernel kills when this process dies (:func:`emdp_drive._process.die_with_parent`), up to
``workers`` at a time. A SUMO error, a crash or a killed child fails that scenario with its
message (``termination = "error: ..."``), never the whole suite.

Time alignment: SUMO writes the FCD row of time ``t`` during the step that ends at ``t + dt``
(``simulation.getTime()`` then reads ``t + dt``), so log row ``k`` is the live state after
``k + 1`` steps from ``begin``. Rerunning a recording with the ego moved to its logged poses
reproduces every vehicle to 1e-6 m (``tests/test_live_sumo.py``).
"""

from __future__ import annotations

import math
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._process import die_with_parent
from .._progress import progress_bar
from ..driving_log import DrivingLog
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..envs.task import DrivingTask
from ..errors import ConfigError, EmdpError
from ..observation import ObservationConfig, observe
from ..shaping import ego_collides
from ..sources.sumo_fcd import centre_to_sumo, sumo_to_centre
from ..sources.sumo_run import SumoScenario, file_digest, resolve_scenario, sumo_command
from .metrics import Check, Metrics, Rollout, Thresholds, compute_metrics
from .policies import EvalContext, as_actor
from .report import Report, ScenarioResult
from .runner import Scenario, Suite, _as_scenarios, _resolve_layout

__all__ = ["LIVE_POLICIES", "LiveRun", "evaluate_live", "live_run_of"]

LIVE_POLICIES = ("expert", "idm", "constant-velocity", "random")
"""Policy names :func:`evaluate_live` builds inside each worker (``idm`` is
:class:`~emdp_drive.baselines.reference.IDMPolicy` bound to the scenario's task)."""

_FIELDS = ("x", "y", "heading", "speed", "length", "width")
_ALIGN_TOLERANCE = 0.05
"""[m] how far a vehicle's live pose at the scenario start may be from its logged one."""


# --------------------------------------------------------------------------------------------
# What to rerun
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LiveRun:
    """How to rerun the SUMO simulation a log came from.

    Attributes:
        files: the scenario's SUMO files.
        seed: SUMO's ``--seed``.
        step_length: SUMO's step [s] (the log's dt).
        begin: the simulation's begin [s] (the log's first step before any slicing).
        lanechange_duration: ``--lanechange.duration`` [s] or None.
        lateral_resolution: ``--lateral-resolution`` [m] or None.
        sumo_args: extra SUMO options the recording used.
    """

    files: SumoScenario
    seed: int
    step_length: float
    begin: float
    lanechange_duration: float | None = 3.0
    lateral_resolution: float | None = None
    sumo_args: tuple[str, ...] = ()

    def command(self, end: float) -> list[str]:
        """libsumo's command line, simulating up to ``end`` [s]."""
        args = sumo_command(
            self.files,
            binary="sumo",
            begin=self.begin,
            end=end,
            step_length=self.step_length,
            seed=self.seed,
            lanechange_duration=self.lanechange_duration,
            lateral_resolution=self.lateral_resolution,
        )
        # the ego may be moved onto another car: SUMO must neither teleport nor remove anyone
        return [*args, "--collision.action", "warn", "--no-step-log", "true", *self.sumo_args]


def _where(scenario: Scenario) -> str:
    if scenario.log_path is not None:
        return str(scenario.log_path)
    return scenario.source or f"scenario {scenario.name!r}"


def live_run_of(
    scenario: Scenario, sumo_scenario: str | os.PathLike[str] | SumoScenario | None = None
) -> LiveRun:
    """The :class:`LiveRun` of ``scenario``'s log, from its metadata (``record_sumo`` writes
    ``scenario``, ``seed``, ``step_length``, ``begin``, the lane-change model and the
    network's SHA-256); ``sumo_scenario`` overrides where the SUMO files are: a scenario, or a
    folder holding one folder per ``metadata['scenario']`` name.

    Raises :class:`ConfigError` naming the log file and the field when the log cannot be
    rerun: not a SUMO recording, its SUMO files missing, another network than the one recorded
    (SHA-256), or a dt that differs from the recorded step (a resampled log).
    """
    where = _where(scenario)
    meta = scenario.log.metadata
    spec = sumo_scenario if sumo_scenario is not None else meta.get("scenario")
    named = meta.get("scenario")
    if (
        sumo_scenario is not None
        and isinstance(named, str)
        and not isinstance(sumo_scenario, SumoScenario)
        and (Path(sumo_scenario) / named).is_dir()
    ):  # a folder of scenario folders, one per metadata['scenario']
        spec = Path(sumo_scenario) / named
    if spec is None:
        raise ConfigError(
            f"{where}: field metadata['scenario'] is missing, so the SUMO run behind this log is "
            "unknown; record it with emdp_drive.sources.sumo.record_sumo or pass "
            "sumo_scenario= (--sumo-scenario) with its SUMO files"
        )
    try:
        files = resolve_scenario(spec)
    except ConfigError as exc:
        raise ConfigError(
            f"{where}: the SUMO inputs of this log (metadata['scenario'] = {spec!r}) are "
            f"missing: {exc}; pass sumo_scenario= (--sumo-scenario) with its folder"
        ) from None
    for path in (files.net_file, *files.route_files, *files.additional_files):
        if not Path(path).is_file():
            raise ConfigError(
                f"{path}: SUMO input of {where} is missing; restore it or pass sumo_scenario="
            )
    recorded = meta.get("net_sha256")
    if recorded is not None and file_digest(files.net_file) != recorded:
        raise ConfigError(
            f"{files.net_file}: not the network {where} was recorded on (field "
            f"metadata['net_sha256'] differs); use the scenario's original net.xml or "
            "re-record the log"
        )
    seed = meta.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(
            f"{where}: field metadata['seed'] = {seed!r} is not SUMO's integer seed; record the "
            "log with record_sumo (it stores the seed)"
        )
    step = float(meta.get("step_length", scenario.log.dt))
    if abs(step - scenario.log.dt) > 1e-9:
        raise ConfigError(
            f"{where}: field 'dt' = {scenario.log.dt:g} s differs from the SUMO step "
            f"metadata['step_length'] = {step:g} s it was recorded with (a resampled log?); "
            "evaluate live on the log as recorded"
        )
    return LiveRun(
        files=files,
        seed=int(seed),
        step_length=step,
        begin=float(meta.get("begin", scenario.log.t0)),
        lanechange_duration=meta.get("lanechange_duration", 3.0),
        lateral_resolution=meta.get("lateral_resolution"),
        sumo_args=tuple(str(a) for a in meta.get("sumo_args", ())),
    )


# --------------------------------------------------------------------------------------------
# The live task: what an Actor reads, from SUMO instead of the replay
# --------------------------------------------------------------------------------------------


class _LiveSim:
    """The part of :class:`~emdp_drive.core.StitchedSim` that actors read (B = 1)."""

    def __init__(self, task: DrivingTask, responsive: np.ndarray) -> None:
        self.demos = task.demos
        self.episode = np.zeros(1, np.int64)
        self.step_index = np.zeros(1, np.int64)
        self.responsive = responsive
        self.unresponsive: dict[str, np.ndarray] = {}
        info = task.demos.episode_info
        self.episode_info = {
            "ego_length": np.asarray(info["ego_length"][:1], np.float64),
            "ego_width": np.asarray(info["ego_width"][:1], np.float64),
        }


class LiveTask:
    """A stand-in for :class:`~emdp_drive.envs.task.DrivingTask` (B = 1) whose other vehicles are
    SUMO's live ones: the layout, kernel, action scaling and demonstrations are the eMDP
    task's (built on the scenario's window), ``observe`` and ``expert_action`` read the live
    state. Every :class:`~emdp_drive.evaluation.Actor` runs on it unchanged."""

    def __init__(self, task: DrivingTask) -> None:
        self.inner = task
        self.kernel = task.kernel
        self.action_kind = task.action_kind
        self.meta_actions = task.meta_actions
        self.num_slots = 1
        self.observation_config = task.observation_config
        self.single_observation_space = task.single_observation_space
        self.single_action_space = task.single_action_space
        self.demos = task.demos
        self.sim = _LiveSim(task, np.array(task.demos.responsive[:1, 0], np.float64))
        self._obs = np.zeros((1, task.single_observation_space.shape[0]), np.float32)

    def physical_action(self, action: Any) -> np.ndarray:
        """The eMDP task's validation and scaling."""
        return self.inner.physical_action(action)

    def observe(self) -> np.ndarray:
        """``[1, F]`` observation of the ego among SUMO's live vehicles (the eMDP's NumPy
        :func:`~emdp_drive.observation.observe`)."""
        sim = self.sim
        info = sim.episode_info
        base = self.observation_config.size
        observe(
            sim.responsive,
            info["ego_length"],
            info["ego_width"],
            sim.unresponsive,
            self.observation_config,
            out=self._obs[:, :base],
            lanes=self.inner.lane_inputs(sim.episode),
        )
        if self._obs.shape[1] > base:  # the task's own features, fed the live traffic
            self.inner.feature_values(
                sim.responsive,
                sim.episode,
                sim.step_index,
                lambda: sim.unresponsive,
                out=self._obs[:, base:],
            )
        return self._obs

    def expert_action(self) -> np.ndarray:
        """:meth:`DrivingTask.expert_action` from the live ego state."""
        sim, demos = self.sim, self.demos
        lengths = demos.lengths[sim.episode]
        nxt = np.minimum(sim.step_index + 1, lengths - 1)
        after = np.minimum(sim.step_index + 2, lengths - 1)
        target = demos.responsive[sim.episode, nxt]
        following = demos.responsive[sim.episode, after]
        physical = self.kernel.track(sim.responsive, target, following, after == nxt)
        return self.kernel.normalise_action(physical).astype(np.float32)


# --------------------------------------------------------------------------------------------
# One scenario in one process
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Job:
    """Everything a worker needs (pickled into the spawn child)."""

    index: int
    scenario: Scenario
    run: LiveRun
    policy: bytes  # pickled policy, or a LIVE_POLICIES name / model path as text
    policy_kind: str  # "pickle", "name" or "path"
    algo: str | None
    action: str
    observation: ObservationConfig | None
    steps_per_action: int
    kernel_params: BicycleParams | None
    meta_actions: np.ndarray | None
    ttc_horizon: float
    terminate_on_collision: bool
    keep_rollouts: bool
    fault: str | None = None  # tests only: see _inject_fault


def _libsumo() -> Any:
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):  # libsumo prints a pyarrow warning
        import libsumo
    return libsumo


def _build_actor(job: _Job, task: LiveTask) -> Any:
    if job.policy_kind == "pickle":
        policy = pickle.loads(job.policy)
    elif job.policy_kind == "path":
        import warnings

        from ..layout import load_policy

        with warnings.catch_warnings():  # the parent warned once when it read the layout
            warnings.simplefilter("ignore", UserWarning)
            policy = load_policy(job.policy.decode(), job.algo)
    else:
        name = job.policy.decode()
        if name == "idm":
            from ..baselines.reference import IDMPolicy

            policy = IDMPolicy(task)
        else:
            policy = name
    return as_actor(policy)


def _inject_fault(fault: str, sumo: Any) -> None:
    """Tests only: what a broken run looks like from outside, at step 5."""
    if fault == "crash":  # a segfault in SUMO kills the process like this
        os.kill(os.getpid(), signal.SIGKILL)
    elif fault == "hang":
        time.sleep(3600)
    elif fault == "sumo-error":  # SUMO raises its own error (libsumo.TraCIException)
        sumo.vehicle.getSpeed("no such vehicle")


def _read_vehicles(sumo: Any, lengths: Mapping[str, float]) -> dict[str, tuple[float, ...]]:
    """SUMO's vehicles now: id -> (x, y, heading, speed, length, width), box centre."""
    vehicle = sumo.vehicle
    ids = [str(v) for v in vehicle.getIDList()]
    if not ids:
        return {}
    # TraCI's getters are per vehicle; SUMO's own step dominates the cost
    front = np.array([vehicle.getPosition(v) for v in ids], np.float64)
    angle = np.array([vehicle.getAngle(v) for v in ids], np.float64)
    speed = np.array([vehicle.getSpeed(v) for v in ids], np.float64)
    length = np.array(
        [lengths[v] if v in lengths else vehicle.getLength(v) for v in ids], np.float64
    )
    width = np.array([vehicle.getWidth(v) for v in ids], np.float64)
    x, y, heading = sumo_to_centre(front[:, 0], front[:, 1], angle, length)
    heading = (heading + np.pi) % (2 * np.pi) - np.pi
    block = np.stack([x, y, heading, speed, length, width], axis=-1)
    return {vid: tuple(row) for vid, row in zip(ids, block.tolist(), strict=True)}


def _run_job(job: _Job) -> ScenarioResult:
    """Run one scenario live (in a worker process) and score it."""
    scenario = job.scenario
    sub_log = scenario.sub_log()
    kernel = None
    if job.kernel_params is not None:
        kernel = KinematicBicycle(replace(job.kernel_params, dt=sub_log.dt))
    task = DrivingTask(
        sub_log,
        ego=None,
        kernel=kernel,
        terminations=(),
        action=job.action,
        meta_actions=job.meta_actions,
        observation=job.observation,
        num_slots=1,
        backend="numpy",
    )
    live = LiveTask(task)
    actor = _build_actor(job, live)
    first, stop = scenario.window()
    steps = stop - first
    log, dt = scenario.log, scenario.log.dt
    ego_column = scenario.ego_column()
    ego_id = str(log.ids[ego_column])
    # the eMDP's layout: every log column (the ego's own never valid), new ids appended
    other_ids = [str(v) for v in log.ids]
    column = {vid: c for c, vid in enumerate(other_ids)}
    # the log's sizes (the sizes its boxes were drawn with) where the log knows the vehicle
    lengths = {
        str(v): float(np.median(log.length[:, c][log.valid[:, c]]))
        for c, v in enumerate(log.ids)
        if log.valid[:, c].any()
    }
    start_time = log.t0 + first * dt  # the scenario's first step, the log's clock
    run = job.run
    handover = round((start_time - run.begin) / dt) + 1  # SUMO steps until log row `first`
    if handover < 1:
        raise ConfigError(
            f"{_where(scenario)}: the scenario starts at {start_time:g} s, before the SUMO "
            f"run's begin {run.begin:g} s (metadata['begin']); fix the log's metadata"
        )
    sumo = _libsumo()
    end = run.begin + (handover + steps + 1) * dt
    sumo.start(run.command(end))
    try:
        for _ in range(handover):
            sumo.simulationStep()
        now = _read_vehicles(sumo, lengths)
        _check_alignment(scenario, first, now, ego_id, log)
        now.pop(ego_id)
        ego = np.array([task.demos.responsive[0, 0]], np.float64)  # the logged expert state
        ego_length = float(live.sim.episode_info["ego_length"][0])
        ego_width = float(live.sim.episode_info["ego_width"][0])
        sumo.vehicle.setSpeedMode(ego_id, 0)
        sumo.vehicle.setLaneChangeMode(ego_id, 0)
        ego_path = np.zeros((steps, 4))
        ego_path[0] = ego[0]
        valid = np.zeros(steps, bool)
        valid[0] = True
        frames: list[dict[str, tuple[float, ...]]] = [now]
        reason = "end"
        ego_in_sumo = True
        action = None
        for t in range(steps - 1):
            others = _others_arrays([now], other_ids, column)
            live.sim.responsive = ego
            live.sim.unresponsive = others
            live.sim.step_index[0] = t
            if action is None or t % job.steps_per_action == 0:
                context = EvalContext(live, np.array([job.index]), np.array([t], np.int64))  # type: ignore[arg-type]
                action = actor(context)
            physical = live.physical_action(action)
            ego = task.kernel.step(ego, live.sim.unresponsive, physical)
            if job.fault is not None and t == 5:
                _inject_fault(job.fault, sumo)
            ego_in_sumo = ego_in_sumo and ego_id in sumo.vehicle.getIDList()
            if ego_in_sumo:
                fx, fy, angle = centre_to_sumo(ego[:, 0], ego[:, 1], ego[:, 2], [ego_length])
                sumo.vehicle.moveToXY(
                    ego_id, "", -1, float(fx[0]), float(fy[0]), float(angle[0]), keepRoute=2
                )
            sumo.simulationStep()
            now = _read_vehicles(sumo, lengths)
            now.pop(ego_id, None)
            frames.append(now)
            ego_path[t + 1] = ego[0]
            valid[t + 1] = True
            if job.terminate_on_collision:
                current = _others_arrays([now], other_ids, column)
                hit = ego_collides(
                    ego,
                    np.array([ego_length]),
                    np.array([ego_width]),
                    current,
                )
                if hit[0]:
                    reason = "collision"
                    break
    finally:
        sumo.close()
    others = _others_arrays(frames, other_ids, column)
    pad = steps - len(frames)
    if pad:  # a terminated run: the others stay where they were (finite, valid False)
        others = {
            k: np.concatenate([v, np.repeat(v[-1:] * (k != "valid"), pad, axis=0)])
            for k, v in others.items()
        }
        others["valid"][len(frames) :] = False
    last = int(np.flatnonzero(valid).max())
    ego_path[last + 1 :] = ego_path[last]
    expert = task.demos.responsive[0, :steps]
    rollout = Rollout(
        ego=ego_path[None],
        expert=expert[None],
        others={k: v[None] for k, v in others.items()},
        valid=valid[None],
        expert_valid=np.ones((1, steps), bool),
        dt=dt,
        ego_length=np.array([ego_length]),
        ego_width=np.array([ego_width]),
    )
    metrics = compute_metrics(rollout, roads=[sub_log.road], ttc_horizon=job.ttc_horizon)
    row = metrics.row(0)
    checks = tuple(scenario.thresholds.check(row))
    return ScenarioResult(
        name=scenario.name,
        ego_id=ego_id,
        metrics=row,
        checks=checks,
        passed=all(c.passed for c in checks),
        termination=reason if ego_in_sumo else f"{reason} (SUMO removed the ego on the way)",
        steps=int(valid.sum()) - 1,
        rollout=rollout if job.keep_rollouts else None,
        road=sub_log.road,
        log_path=scenario.log_path,
        agent_type=None,
        log_start=float(sub_log.t0),
        source=str(sub_log.metadata.get("source") or ""),
    )


def _others_arrays(
    frames: Sequence[Mapping[str, tuple[float, ...]]],
    other_ids: list[str],
    column: dict[str, int],
) -> dict[str, np.ndarray]:
    """``[T, N]`` arrays of the other vehicles: the log's columns, then new ids (appended to
    ``other_ids``/``column`` in place) in order of appearance."""
    for frame in frames:
        for vid in frame:
            if vid not in column:
                column[vid] = len(other_ids)
                other_ids.append(vid)
    count = len(other_ids)
    block = np.zeros((len(frames), count, len(_FIELDS)))
    block[..., 4:6] = (5.0, 1.8)  # finite sizes for absent slots
    valid = np.zeros((len(frames), count), bool)
    for t, frame in enumerate(frames):
        if frame:
            cols = np.fromiter((column[v] for v in frame), np.int64, len(frame))
            block[t, cols] = np.array(list(frame.values()))
            valid[t, cols] = True
    out = {name: block[..., k] for k, name in enumerate(_FIELDS)}
    out["valid"] = valid
    return out


def _check_alignment(
    scenario: Scenario,
    first: int,
    now: Mapping[str, tuple[float, ...]],
    ego_id: str,
    log: DrivingLog,
) -> None:
    """ConfigError unless the rerun matches the log at the scenario start: the ego is there
    and every logged vehicle SUMO has is where the log has it."""
    where = _where(scenario)
    if ego_id not in now:
        raise ConfigError(
            f"{where}: the ego {ego_id!r} is not in the SUMO run at the scenario start "
            f"({log.t0 + first * log.dt:g} s); the route files or seed are not the ones the log "
            "was recorded with (field 'ego' / metadata['seed'])"
        )
    ids = [v for v in now if v in set(map(str, log.ids))]
    columns = np.array([log.index_of(v) for v in ids], np.int64)
    logged_valid = log.valid[first, columns]
    pose = np.array([now[v][:2] for v in ids])
    logged = np.stack([log.x[first, columns], log.y[first, columns]], -1)
    error = np.where(logged_valid, np.hypot(*(pose - logged).T), 0.0)
    worst = int(np.argmax(error)) if error.size else 0
    if error.size and error[worst] > _ALIGN_TOLERANCE:
        raise ConfigError(
            f"{where}: the SUMO rerun does not reproduce the log at the scenario start: vehicle "
            f"{ids[worst]!r} is {error[worst]:.3g} m from its logged pose; the scenario's SUMO "
            "files, seed or options differ from the recording (metadata['scenario'], "
            "metadata['seed'], metadata['sumo_args'])"
        )


def _worker(conn: Any, job: _Job, parent: int) -> None:
    """The spawn child: run one job, send ("ok", result) or ("error", message)."""
    die_with_parent(parent)
    try:
        result = _run_job(job)
        conn.send(("ok", result))
    except EmdpError as exc:
        conn.send(("error", " ".join(str(exc).split())))
    except Exception as exc:  # SUMO's own errors (libsumo.TraCIException...) and bugs
        detail = traceback.format_exc(limit=3).strip().splitlines()[-1]
        conn.send(("error", f"{type(exc).__name__}: {exc} ({detail})"))
    finally:
        conn.close()


# --------------------------------------------------------------------------------------------
# Fan-out
# --------------------------------------------------------------------------------------------


def _failed(scenario: Scenario, message: str) -> ScenarioResult:
    nan = float("nan")
    metrics = dict.fromkeys(Metrics.summary_names(), nan)
    return ScenarioResult(
        name=scenario.name,
        ego_id=scenario.ego_id,
        metrics=metrics,
        checks=(Check("live_sumo", "live_sumo", nan, nan, False),),
        passed=False,
        termination=f"error: {message}",
        steps=0,
        road=scenario.log.road,
        log_path=scenario.log_path,
        log_start=float(scenario.log.t0),
        source=str(scenario.log.metadata.get("source") or ""),
    )


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _fan_out(
    jobs: Sequence[_Job], workers: int, timeout: float | None, bar: Any
) -> list[ScenarioResult]:
    """Run every job in its own spawn child, ``workers`` at a time."""
    context = multiprocessing.get_context("spawn")
    results: dict[int, ScenarioResult] = {}
    pending = list(jobs)
    running: list[_Worker] = []
    try:
        while pending or running:
            while pending and len(running) < workers:
                job = pending.pop(0)
                receive, send = context.Pipe(duplex=False)
                process = context.Process(
                    target=_worker, args=(send, job, os.getpid()), daemon=True
                )
                process.start()
                send.close()
                running.append(_Worker(job, process, receive, time.monotonic()))
            wait = None
            if timeout is not None:
                oldest = min(w.started for w in running)
                wait = max(0.0, oldest + timeout - time.monotonic())
            # the pipe as well as the exit: a big result blocks the child until it is read
            handles = [w.receive for w in running] + [w.process.sentinel for w in running]
            ready = set(multiprocessing.connection.wait(handles, timeout=wait))
            now = time.monotonic()
            for worker in list(running):
                if worker.receive in ready or worker.process.sentinel in ready:
                    result = _collect(worker)
                elif timeout is not None and now - worker.started > timeout:
                    worker.stop()
                    result = _failed(
                        worker.job.scenario, f"live SUMO run exceeded timeout={timeout:g} s"
                    )
                else:
                    continue
                running.remove(worker)
                results[worker.job.index] = result
                bar.update(1)
    finally:
        for worker in running:  # interrupted: no orphans
            worker.stop()
    return [results[job.index] for job in jobs]


@dataclass
class _Worker:
    """One running child."""

    job: _Job
    process: Any
    receive: Any
    started: float

    def stop(self) -> None:
        self.process.kill()
        self.process.join()
        self.receive.close()


def _collect(worker: _Worker) -> ScenarioResult:
    """The child's result, read before it is joined; a child that died unheard fails."""
    job, process, receive = worker.job, worker.process, worker.receive
    message: tuple[str, Any] | None = None
    try:
        message = receive.recv()
    except (EOFError, OSError, pickle.UnpicklingError):
        message = None
    finally:
        receive.close()
    process.join()
    if message is None:
        return _failed(
            job.scenario,
            f"the live SUMO process of scenario {job.scenario.name!r} died "
            f"({_exit_text(process.exitcode)}) before it reported",
        )
    kind, payload = message
    if kind == "ok":
        return payload  # type: ignore[no-any-return]
    return _failed(job.scenario, str(payload))


def _encode_policy(policy: Any) -> tuple[bytes, str]:
    if isinstance(policy, str) and policy in LIVE_POLICIES:
        return policy.encode(), "name"
    if isinstance(policy, (str, os.PathLike)):
        path = Path(policy)
        if path.suffix in (".zip", ".pt") and path.is_file():
            return str(path.resolve()).encode(), "path"
        raise ConfigError(
            f"evaluate_live: policy {str(policy)!r} is neither one of {', '.join(LIVE_POLICIES)} "
            "nor a saved model file (.zip / .pt) that exists"
        )
    try:
        return pickle.dumps(policy), "pickle"
    except Exception:
        try:
            import cloudpickle
        except ImportError:
            cloudpickle = None
        if cloudpickle is not None:
            try:
                return cloudpickle.dumps(policy), "pickle"
            except Exception:
                pass
    raise ConfigError(
        f"evaluate_live: the policy {type(policy).__name__} cannot be sent to a worker process "
        "(not picklable); pass a saved model's path, a reference policy name or a module-level "
        "function"
    )


def evaluate_live(
    policy: Any,
    scenarios: Suite | str | os.PathLike[str] | Scenario | DrivingLog | Iterable[Any],
    *,
    sumo_scenario: str | os.PathLike[str] | SumoScenario | None = None,
    thresholds: Thresholds | None = None,
    workers: int = 2,
    timeout: float | None = 600.0,
    action: str | None = None,
    observation: ObservationConfig | None = None,
    steps_per_action: int | None = None,
    kernel_params: BicycleParams | None = None,
    meta_actions: np.ndarray | None = None,
    ttc_horizon: float = 3.0,
    terminate_on_collision: bool = False,
    keep_rollouts: bool = True,
    progress: bool = False,
    algo: str | None = None,
    _fault: str | None = None,
) -> Report:
    """Run ``policy`` closed loop in live SUMO on every scenario (module docstring).

    Args:
        policy: what :func:`~emdp_drive.evaluation.evaluate` accepts, sent to each worker by
            pickle (cloudpickle when installed), or a name of :data:`LIVE_POLICIES`, or the
            path of a saved model (``.zip`` SB3 with ``algo``, ``.pt`` BC) the workers load.
        scenarios: as :func:`~emdp_drive.evaluation.evaluate`; every log must come from SUMO
            (:func:`live_run_of`).
        sumo_scenario: the SUMO files of every log, overriding ``metadata['scenario']``, or a
            folder with one scenario folder per ``metadata['scenario']`` name.
        workers: SUMO processes at a time (one per scenario).
        timeout: seconds one scenario may take before its process is killed and it fails.
        action, observation, steps_per_action, kernel_params, meta_actions, ttc_horizon,
        terminate_on_collision, keep_rollouts, progress: as in
            :func:`~emdp_drive.evaluation.evaluate`.
        algo: the SB3 class of a ``.zip`` policy path (None: ``"ppo"``).

    Every scenario is checked before any SUMO starts (:func:`live_run_of`), so bad input
    raises :class:`ConfigError`; what fails once SUMO runs fails that scenario only.
    """
    saved = getattr(policy, "task_layout", None)
    if isinstance(policy, (str, os.PathLike)) and Path(policy).suffix in (".zip", ".pt"):
        from ..layout import load_policy

        if not Path(policy).is_file():
            raise ConfigError(f"{policy}: no such model file; pass a saved SB3 (.zip) or BC (.pt)")
        saved = load_policy(policy, algo).task_layout  # the layout the workers will see
    layout = _resolve_layout(
        saved,
        action=action,
        observation=observation,
        steps_per_action=steps_per_action,
        kernel_params=kernel_params,
        meta_actions=meta_actions,
    )
    if int(layout["steps_per_action"]) < 1:
        raise ConfigError(
            f"evaluate_live: 'steps_per_action' must be >= 1, got {layout['steps_per_action']}"
        )
    if isinstance(workers, bool) or int(workers) < 1:
        raise ConfigError(f"evaluate_live: 'workers' must be >= 1, got {workers}")
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise ConfigError(f"evaluate_live: 'timeout' must be > 0 s or None, got {timeout}")
    scenario_list, suite_name = _as_scenarios(scenarios, thresholds)
    runs = [live_run_of(s, sumo_scenario) for s in scenario_list]
    for s in scenario_list:
        s.window()  # window errors now, not in a worker
    encoded, kind = _encode_policy(policy)
    if kind == "pickle":
        name = as_actor(policy).name
    elif kind == "path":
        name = Path(encoded.decode()).stem
    else:
        name = encoded.decode()
    jobs = [
        _Job(
            index=i,
            scenario=s,
            run=run,
            policy=encoded,
            policy_kind=kind,
            algo=algo,
            action=layout["action"],
            observation=layout["observation"],
            steps_per_action=int(layout["steps_per_action"]),
            kernel_params=layout["kernel_params"],
            meta_actions=layout["meta_actions"],
            ttc_horizon=float(ttc_horizon),
            terminate_on_collision=bool(terminate_on_collision),
            keep_rollouts=bool(keep_rollouts),
            fault=_fault,
        )
        for i, (s, run) in enumerate(zip(scenario_list, runs, strict=True))
    ]
    bar = progress_bar(progress, total=len(jobs), desc=f"live sumo {name}", unit="scenario")
    try:
        results = _fan_out(jobs, int(workers), timeout, bar)
    finally:
        bar.close()
    return Report(policy=name, results=tuple(results), suite=suite_name)
