"""The pytest plugin: one test per scenario, suite from option, ini or marker; test ids named by\nthe user's file wherever pytest runs."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

SUITE = Path(__file__).resolve().parents[1] / "emdp_drive" / "suites" / "basic" / "suite.toml"

TESTS = """
def test_expert(scenario):
    assert scenario.run("expert").passed

def test_constant_velocity(scenario):
    assert scenario.run("constant-velocity").passed
"""


def test_suite_from_the_command_line_parametrises_scenario(pytester):
    pytester.makepyfile(test_user=TESTS)
    result = pytester.runpytest(f"--emdp-suite={SUITE}", "-v")
    result.assert_outcomes(passed=4, failed=4)
    result.stdout.fnmatch_lines(
        [
            "test_user.py::test_expert[[]cut_in[]] PASSED*",
            "test_user.py::test_constant_velocity[[]stop_and_go[]] FAILED*",
        ]
    )
    result.stdout.fnmatch_lines(
        ["*ScenarioResult cut_in: FAIL allow_collision (collided=1, limit 0)*"]
    )


def test_suite_from_the_ini_file_and_from_a_marker(pytester):
    suite_dir = pytester.mkdir("suites")
    for source in SUITE.parent.iterdir():
        (suite_dir / source.name).write_bytes(source.read_bytes())
    pytester.makeini("[pytest]\nemdp_suite = suites/suite.toml\n")
    pytester.makepyfile(
        test_ini="def test_expert(scenario):\n    assert scenario.run('expert').passed\n"
    )
    result = pytester.runpytest()
    result.assert_outcomes(passed=4)
    pytester.makepyfile(
        test_marker=(
            "import pytest\n"
            "@pytest.mark.emdp_suite('suites/suite.toml')\n"
            "def test_names(scenario):\n"
            "    assert scenario.name in {'car_following', 'cut_in', 'merge', 'stop_and_go'}\n"
        )
    )
    result = pytester.runpytest("test_marker.py")
    result.assert_outcomes(passed=4)


def test_missing_suite_is_a_clear_usage_error(pytester):
    pytester.makepyfile(test_user="def test_x(scenario):\n    pass\n")
    result = pytester.runpytest()
    assert result.ret != 0
    assert "no suite is set; pass --emdp-suite PATH" in result.stdout.str() + result.stderr.str()
    bad = pytester.makefile(".toml", bad="[[scenario]]\nname = 'a'\n")
    result = pytester.runpytest("--emdp-suite", str(bad))
    assert result.ret != 0
    assert "missing key 'log'" in result.stdout.str() + result.stderr.str()


def test_leaves_other_scenario_arguments_alone(pytester):
    pytester.makeconftest(
        """
import pytest

@pytest.fixture
def scenario():
    return "their own fixture"
"""
    )
    pytester.makepyfile(
        test_other="""
import pytest

def test_fixture(scenario):
    assert scenario == "their own fixture"

@pytest.mark.parametrize("scenario", ["a", "b"])
def test_parametrized(scenario):
    assert scenario in "ab"
"""
    )
    result = pytester.runpytest()
    result.assert_outcomes(passed=3)


def _project_with_a_suite(root: Path) -> Path:
    """A folder configuring pytest (as a clone of emdp_drive does) that holds a copy of the
    basic suite, like a checkout or a virtualenv inside a project; returns the suite file."""
    project = root / "emdp_drive"
    (project / "suites").mkdir(parents=True)
    (project / "pyproject.toml").write_text("[tool.pytest.ini_options]\naddopts = '-ra'\n")
    for source in SUITE.parent.iterdir():
        (project / "suites" / source.name).write_bytes(source.read_bytes())
    return project / "suites" / "suite.toml"


def test_a_suite_path_from_another_project_does_not_rename_the_tests(pytester, monkeypatch):
    """Before: ``pytest test_user.py --emdp-suite ../emdp_drive/suites/suite.toml`` made the
    other project pytest's rootdir (pytest reads paths before plugins load), and the failing
    scenarios were listed as ``../emdp_drive::test_constant_velocity[...]``."""
    suite = _project_with_a_suite(pytester.path)
    work = pytester.mkdir("work")
    (work / "test_user.py").write_text(TESTS)
    monkeypatch.chdir(work)
    result = pytester.runpytest("test_user.py", "--emdp-suite", "../emdp_drive/suites/suite.toml")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    text = result.stdout.str() + result.stderr.str()
    assert "../emdp_drive::" not in text
    assert "Write the option with '=': --emdp-suite=../emdp_drive/suites/suite.toml" in text
    assert str(suite.parents[1]) in text, "names the rootdir pytest chose"
    result = pytester.runpytest("test_user.py", "--emdp-suite=../emdp_drive/suites/suite.toml")
    result.assert_outcomes(passed=4, failed=4)
    summary = [line for line in result.stdout.lines if line.startswith("FAILED ")]
    assert len(summary) == 4 and all(line.startswith("FAILED test_user.py::") for line in summary)


def test_a_suite_path_in_the_same_project_is_fine_with_a_space(pytester):
    (pytester.path / "suites").mkdir()
    for source in SUITE.parent.iterdir():
        (pytester.path / "suites" / source.name).write_bytes(source.read_bytes())
    pytester.makepyfile(test_user=TESTS)
    result = pytester.runpytest("test_user.py", "--emdp-suite", "suites/suite.toml", "-rf")
    result.assert_outcomes(passed=4, failed=4)
    result.stdout.fnmatch_lines(["FAILED test_user.py::test_constant_velocity[[]cut_in[]]*"])
