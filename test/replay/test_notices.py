"""What the player says on stderr (:mod:`stmot_ros.replay.notices`): one ``stmot replay:`` line, and a
wait's notice once, only when the wait has lasted long enough. No ROS."""
from __future__ import annotations

import pytest

from stmot_ros.replay.notices import WaitNotice, say


def test_say_prints_one_line_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    say("warning: something")
    out = capsys.readouterr()
    assert out.err == "stmot replay: warning: something\n" and out.out == ""


def test_a_wait_notice_says_once_and_only_when_due(capsys: pytest.CaptureFixture[str]) -> None:
    asked: list[int] = []

    def what() -> str:
        asked.append(1)
        return "a node publishing /tracks"

    late = WaitNotice(what, after=3600.0)
    late.tick()
    assert not late.said and asked == [] and capsys.readouterr().err == ""  # not due: not even evaluated
    due = WaitNotice(what, after=0.0)
    due.tick()
    due.tick()
    assert due.said and asked == [1]
    assert capsys.readouterr().err == "stmot replay: waiting for a node publishing /tracks\n"
    WaitNotice("a fixed text", after=0.0).tick()
    assert capsys.readouterr().err == "stmot replay: waiting for a fixed text\n"
