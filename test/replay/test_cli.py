"""``stmot replay`` as a command: bad input gives a clear error naming the bag / topic / type and exit code 2,
before any ROS traffic; the sub-command plugs into an ``argparse`` parser as ``stmot`` will use it."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from stmot_ros.errors import StmotError
from stmot_ros.replay import PlayOptions, ReplayError, play
from stmot_ros.replay.cli import add_parser, configure_parser, main, options_from_args, run
from test.replay.bags import DETS, IMAGE, BagInfo, make_unknown_type_bag
from test.replay.helpers import replay
from test.ros_env import DomainClaim


def test_missing_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "nope")]) == 2
    assert f"bag {tmp_path / 'nope'}: not found" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "not a rosbag2 bag (no metadata.yaml)" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    assert main([str(bad)]) == 2
    assert f"bag {bad}: cannot be read" in capsys.readouterr().err


def test_missing_topic(bag30: BagInfo, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(bag30.path), "--topics", DETS, "/nope"]) == 2
    err = capsys.readouterr().err
    assert "no topic /nope" in err and IMAGE in err and str(bag30.path) in err
    assert main([str(bag30.path), "--remap", "/nope:=/x"]) == 2
    assert "--remap of /nope" in capsys.readouterr().err
    assert main([str(bag30.path), "--lockstep", "--lockstep-topic", "/nope"]) == 2
    assert "lockstep topic /nope" in capsys.readouterr().err
    assert main([str(bag30.path), "--lockstep", "--topics", "/tf_static"]) == 2
    assert "no lockstep topic" in capsys.readouterr().err


def test_unknown_type(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = make_unknown_type_bag(tmp_path / "unknown")
    assert main([str(bag)]) == 2
    err = capsys.readouterr().err
    assert "topic /thing" in err and "unknown message type 'stmot_nope/msg/Thing'" in err and str(bag) in err
    assert "--skip-unknown-types" in err
    with pytest.raises(ReplayError, match="stmot_nope/msg/Thing") as info:
        play(bag, PlayOptions(rate=0))
    assert isinstance(info.value, StmotError)


def test_skip_unknown_types_plays_the_rest(tmp_path: Path, domain: DomainClaim) -> None:
    bag = make_unknown_type_bag(tmp_path / "unknown")
    summary = tmp_path / "s.json"
    p = replay([str(bag), "--rate", "0", "--skip-unknown-types", "--summary-json", str(summary)], domain.env())
    assert p.finish() == 0, p.stderr
    assert "warning: skipping topic /thing" in p.stderr
    report = json.loads(summary.read_text())
    assert report["published"] == {"/chatter": 1} and "/thing" in report["skipped"]


@pytest.mark.parametrize("args, message", [
    (["--rate", "-1"], "rate -1.0 must be >= 0"),
    (["--window", "0"], "window 0"),
    (["--record-topics", "/tracks"], "needs --record"),
    (["--lockstep-ahead", "-1"], "lockstep ahead -1 must be >= 0"),
    (["--remap", "/a=/b"], "expected OLD:=NEW"),
    (["--start-offset", "99"], "past its end"),
    (["--clock", "0"], "clock rate"),
    (["--prefault-mb", "500"], "--prefault-mb 500: expected 0 to 112"),
])
def test_bad_options(bag30: BagInfo, args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(bag30.path), *args]) == 2
    assert message in capsys.readouterr().err


def test_defaults_need_no_flags(bag30: BagInfo, tmp_path: Path) -> None:
    """--record alone records the lockstep output; lockstep-ahead is left to the node's output_lag."""
    opt = options_from_args(configure_parser(argparse.ArgumentParser()).parse_args(
        [str(bag30.path), "--lockstep", "--record", str(tmp_path / "rec")]))
    assert opt.record_topics == ("/tracks",) and opt.lockstep_ahead is None and opt.wait_for_subscribers == 0


def test_subcommand_wiring(bag30: BagInfo, tmp_path: Path) -> None:
    parser = argparse.ArgumentParser(prog="stmot")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = parser.parse_args(["replay", str(bag30.path), "--rate", "0", "--topics", DETS, "--remap",
                              f"{DETS}:=/d2", "--clock", "--wait-for-subscribers", "2", "--lockstep",
                              "--record", str(tmp_path / "r"), "--record-topics", "/tracks", "--loop"])
    assert args.func is run
    opt = options_from_args(args)
    assert (opt.rate, opt.topics, dict(opt.remap), opt.clock_hz, opt.wait_for_subscribers) == \
        (0.0, (DETS,), {DETS: "/d2"}, 40.0, 2)
    assert opt.lockstep and opt.lossless and opt.loop and opt.record == tmp_path / "r"
    assert opt.record_topics == ("/tracks",) and opt.shm_profile
    args = parser.parse_args(["replay", str(tmp_path / "missing")])
    with pytest.raises(ReplayError, match="not found"):  # stmot's main turns it into exit code 2
        run(args)


def _parsed(bag: Path, *extra: str) -> argparse.Namespace:
    return configure_parser(argparse.ArgumentParser()).parse_args([str(bag), "--prefault-mb", "0", "-q", *extra])


def test_a_signal_is_a_clean_stop_with_exit_0(bag30: BagInfo, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """SIGTERM (or SIGINT) during the playback sets the stop event, and the command ends with exit code 0 and one
    line saying how far it got; a second signal stops at once (KeyboardInterrupt), also exit code 0."""
    import os
    import signal

    from stmot_ros.replay.report import PlayReport

    def fake_play(bag: Path, options: PlayOptions, *, stop: object) -> PlayReport:
        os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next line
        assert stop.is_set()  # type: ignore[attr-defined]
        return PlayReport(bag, {}, {}, interrupted=True, frames_expected=30, frames_played=3,
                          incomplete_reason="interrupted")

    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    monkeypatch.setattr("stmot_ros.replay.player.play", fake_play)
    assert run(_parsed(bag30.path)) == 0
    assert "stmot replay: interrupted by SIGTERM after 3 of 30 frames" in capsys.readouterr().err

    def twice(bag: Path, options: PlayOptions, *, stop: object) -> PlayReport:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)  # the second: raises KeyboardInterrupt here
        raise AssertionError("not reached")

    monkeypatch.setattr("stmot_ros.replay.player.play", twice)
    assert run(_parsed(bag30.path)) == 0
    assert "stmot replay: interrupted: stopped at once" in capsys.readouterr().err
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before  # handlers restored
