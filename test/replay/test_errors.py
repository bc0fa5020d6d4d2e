"""ReplayError is a StmotError (one line, exit code 2); Stopped is no error at all: the player's waits raise it
when the user stops the playback, and the player catches it."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.cli import main
from stmot_ros.errors import StmotError
from stmot_ros.replay.errors import ReplayError, Stopped
from test.ros_env import DomainClaim, ros_domain  # noqa: F401  (the isolation variables, should ROS start)


def test_replay_error_is_a_stmot_error_and_stopped_is_not() -> None:
    assert issubclass(ReplayError, StmotError)
    assert issubclass(Stopped, Exception) and not issubclass(Stopped, StmotError)
    assert ReplayError.__doc__ and Stopped.__doc__


def test_a_bad_option_is_one_line_before_ros_starts(ros_domain: DomainClaim, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "none"), "--prefault-mb", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stmot replay: error: --prefault-mb -1"), err


def test_a_missing_bag_is_one_line_naming_it(ros_domain: DomainClaim, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stmot replay: error: ") and str(tmp_path / "none") in err[0], err
