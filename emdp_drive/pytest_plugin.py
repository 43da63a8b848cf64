"""A pytest plugin: one test per scenario of a suite, through a ``scenario`` argument.

    # test_planner.py
    def test_planner(scenario):
        assert scenario.run(my_planner).passed

The suite is found, first match wins, from:

1. a marker on the test, module or class: ``@pytest.mark.emdp_suite("path/suite.toml")`` (path
   relative to the test file);
2. the command line: ``pytest --emdp-suite path/suite.toml`` (relative to the working folder);
3. the ini setting ``emdp_suite = path/suite.toml`` (relative to the ini file's folder).

A suite path may also be the name of a packaged suite (``--emdp-suite basic``).

Each scenario becomes one test id (the scenario's name). ``scenario`` is an
:class:`emdp_drive.evaluation.runner.Scenario`; ``scenario.run(policy, **options)`` returns its
:class:`~emdp_drive.evaluation.report.ScenarioResult`, whose ``repr`` lists the failed checks so the
assertion message says what broke.

A saved model: ``pytest --emdp-policy runs/ppo/model.zip`` (or the ini setting
``emdp_policy``; ``--emdp-algo`` names its SB3 class, default ``ppo``) gives the
``emdp_policy`` fixture, the model read with the task layout it was saved with
(:func:`emdp_drive.layout.load_policy`), so ``scenario.run(emdp_policy)`` scores it in the task
it was trained for::

    def test_model(scenario, emdp_policy):
        assert scenario.run(emdp_policy).passed

The plugin is loaded by the ``pytest11`` entry point once emdp_drive is installed (do not also
pass ``-p emdp_drive.pytest_plugin``: pytest then reports it as already registered).

Give a suite or model *path* with ``=``: ``--emdp-suite=../x/suite.toml``. pytest chooses its
rootdir and config file from the command line's paths before any plugin is loaded, so it takes
the value of ``--emdp-suite ../x/suite.toml`` for a test path; when that path lies in another
project (e.g. a clone of emdp_drive, whose ``pyproject.toml`` configures pytest), that project
becomes the rootdir, its settings apply, and a test file outside it is listed by the rootdir's
name (``../emdp_drive::test_model[cut_in]``). The plugin stops such a run with a usage error
that says so.
"""

from __future__ import annotations

import itertools
import os
import shlex
from pathlib import Path
from typing import Any

import pytest

from .errors import ConfigError

_MARKER = "emdp_suite"
_POLICY = "emdp_policy"


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("emdp_drive", "emdp_drive scenario suites")
    group.addoption(
        "--emdp-suite",
        action="store",
        default=None,
        metavar="PATH",
        help="scenario suite (.toml) whose scenarios parametrise the 'scenario' argument",
    )
    parser.addini(_MARKER, "scenario suite (.toml) for the 'scenario' argument", default="")
    group.addoption(
        "--emdp-policy",
        action="store",
        default=None,
        metavar="PATH",
        help="saved model (.zip SB3, .pt BC) for the 'emdp_policy' fixture, read with its layout",
    )
    group.addoption(
        "--emdp-algo", action="store", default=None, help="SB3 class of --emdp-policy (ppo)"
    )
    parser.addini(_POLICY, "saved model for the 'emdp_policy' fixture", default="")


_PATH_OPTIONS = ("--emdp-suite", "--emdp-policy")


def _rootdir_from_an_option(config: pytest.Config) -> str | None:
    """Why the run's rootdir is wrong, or None: pytest took the path after ``--emdp-suite`` or
    ``--emdp-policy`` (written with a space) for a test path when it chose the rootdir, and the
    tests (or the folder pytest runs in, without test paths) lie outside that rootdir."""
    here = config.invocation_params.dir
    args = shlex.split(os.environ.get("PYTEST_ADDOPTS", "")) + list(config.invocation_params.args)
    root = config.rootpath.resolve()

    def inside(path: Path) -> bool:
        return path == root or root in path.parents

    given = [
        (option, value)
        for option, value in itertools.pairwise(args)
        if option in _PATH_OPTIONS and (here / value).exists() and inside((here / value).resolve())
    ]
    if not given:
        return None
    if config.args_source == pytest.Config.ArgsSource.ARGS:
        tests = [(here / str(a).split("::")[0]).resolve() for a in config.args]
    else:
        tests = [here.resolve()]
    outside = [t for t in tests if t.exists() and not inside(t)]
    if not outside:
        return None
    option, value = given[0]
    settings = f" and its settings from {config.inipath}" if config.inipath else ""
    return (
        f"emdp_drive: pytest took the path after {option} for a test path when it chose its "
        f"rootdir ({root}){settings}, since it reads paths before plugins load; {outside[0]} "
        f"lies outside it, so its tests would be listed under the wrong name and settings. "
        f"Write the option with '=': {option}={value}"
    )


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", f"{_MARKER}(path): the scenario suite (.toml) that parametrises 'scenario'"
    )
    problem = _rootdir_from_an_option(config)
    if problem is not None:
        raise pytest.UsageError(problem)


@pytest.fixture(scope="session")
def emdp_policy(pytestconfig: pytest.Config) -> Any:
    """The model of ``--emdp-policy`` (or the ``emdp_policy`` ini setting, relative to the ini
    file), read with its task layout: a :class:`~emdp_drive.layout.SavedPolicy`."""
    from .layout import load_policy

    option = pytestconfig.getoption("--emdp-policy")
    if option:
        path = Path(option)
    else:
        ini = pytestconfig.getini(_POLICY)
        if not ini:
            raise pytest.UsageError(
                "the 'emdp_policy' fixture needs a model: pass --emdp-policy PATH or set "
                "'emdp_policy = PATH' in the ini file"
            )
        base = pytestconfig.inipath.parent if pytestconfig.inipath else pytestconfig.rootpath
        path = base / str(ini)
    try:
        return load_policy(path, pytestconfig.getoption("--emdp-algo"))
    except ConfigError as exc:
        raise pytest.UsageError(f"emdp_drive policy: {exc}") from None


def _suite_path(metafunc: pytest.Metafunc) -> Path | None:
    marker = metafunc.definition.get_closest_marker(_MARKER)
    if marker is not None:
        if len(marker.args) != 1:
            raise pytest.UsageError(
                f"{metafunc.definition.nodeid}: @pytest.mark.{_MARKER} takes one path argument"
            )
        return Path(metafunc.definition.path).parent / str(marker.args[0])
    option = metafunc.config.getoption("--emdp-suite")
    if option:
        return Path(option)
    ini = metafunc.config.getini(_MARKER)
    if ini:
        base = (
            metafunc.config.inipath.parent if metafunc.config.inipath else metafunc.config.rootpath
        )
        return base / str(ini)
    return None


def _scenario_provided_elsewhere(metafunc: pytest.Metafunc) -> bool:
    """True when the test parametrizes ``scenario`` itself or a fixture of that name exists:
    the plugin is installed for every project in the environment and must not take over an
    unrelated argument that happens to share the name."""
    for marker in metafunc.definition.iter_markers("parametrize"):
        names = marker.args[0] if marker.args else marker.kwargs.get("argnames", ())
        if isinstance(names, str):
            names = [name.strip() for name in names.split(",")]
        if "scenario" in names:
            return True
    fixture_defs = getattr(metafunc, "_arg2fixturedefs", {}) or {}
    return "scenario" in fixture_defs


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "scenario" not in metafunc.fixturenames or _scenario_provided_elsewhere(metafunc):
        return
    path = _suite_path(metafunc)
    if path is None:
        raise pytest.UsageError(
            f"{metafunc.definition.nodeid} takes 'scenario' but no suite is set; pass "
            f"--emdp-suite PATH, set 'emdp_suite = PATH' in the ini file, or mark the test with "
            f"@pytest.mark.{_MARKER}(PATH)"
        )
    from .evaluation.runner import load_suite  # here: a pytest run without a suite loads no env

    try:
        suite = load_suite(path)
    except ConfigError as exc:
        raise pytest.UsageError(f"emdp_drive suite: {exc}") from None
    scenarios: list[Any] = list(suite.scenarios)
    metafunc.parametrize("scenario", scenarios, ids=[s.name for s in scenarios])
