"""Processes for the replay tests: the player CLI and the helper nodes of :mod:`test.replay.nodes`, each in a
process of its own on the test's ROS domain, with every wait bounded (no fixed sleeps)."""
from __future__ import annotations

import contextlib
import json
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from stmot_ros.replay.graph import GraphNode, publishers_of, subscriptions_of

REPO = Path(__file__).resolve().parents[2]
TIMEOUT = 60.0  # seconds: upper bound for one process on a loaded 2-core machine (never a wait in itself)


class Proc:
    """A subprocess whose stdout lines are collected by a thread, so that a test can wait for a line."""

    def __init__(self, args: Sequence[str], env: Mapping[str, str]) -> None:
        self.args = list(args)
        self.popen = subprocess.Popen(self.args, cwd=REPO, env=dict(env), stdin=subprocess.DEVNULL,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._q: queue.Queue[str | None] = queue.Queue()
        self._err: list[str] = []
        threading.Thread(target=self._read, args=(self.popen.stdout, self._q), daemon=True).start()
        self._err_thread = threading.Thread(target=self._read_err, daemon=True)
        self._err_thread.start()

    @staticmethod
    def _read(stream: Any, q: queue.Queue[str | None]) -> None:
        for line in stream:
            q.put(line.rstrip("\n"))
        q.put(None)

    def _read_err(self) -> None:
        for line in self.popen.stderr:
            self._err.append(line)

    @property
    def stderr(self) -> str:
        return "".join(self._err)

    def wait_line(self, pred: Callable[[str], bool] | str, timeout: float = TIMEOUT) -> str:
        """The first (new) stdout line for which ``pred`` holds (or that equals / starts with the string)."""
        test = pred if callable(pred) else (lambda s, p=pred: s == p or s.startswith(p + " "))
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"{self.args}: no matching line within {timeout} s; stdout {self.lines[-5:]}, "
                                   f"stderr {self.stderr[-2000:]}")
            try:
                line = self._q.get(timeout=remaining)
            except queue.Empty:
                continue
            if line is None:
                raise RuntimeError(f"{self.args} ended (rc {self.popen.wait()}) before a matching line; stdout "
                                   f"{self.lines[-5:]}, stderr {self.stderr[-3000:]}")
            self.lines.append(line)
            if test(line):
                return line

    def finish(self, timeout: float = TIMEOUT) -> int:
        """Wait for the process to end (killing it after ``timeout``); returns the exit code."""
        try:
            rc = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise TimeoutError(f"{self.args} did not end within {timeout} s; stderr {self.stderr[-3000:]}")
        while True:  # drain stdout
            line = self._q.get(timeout=10)
            if line is None:
                break
            self.lines.append(line)
        self._err_thread.join(timeout=10)
        return rc

    def json_line(self) -> Any:
        """The last stdout line, parsed as JSON (the helper nodes' final report)."""
        return json.loads(self.lines[-1])

    def signal(self, sig: int = signal.SIGINT) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def stop(self) -> None:
        """End the process if it still runs (SIGTERM, then SIGKILL)."""
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()


def node(kind: str, args: Sequence[str], env: Mapping[str, str]) -> Proc:
    """Start a helper node of :mod:`test.replay.nodes` and wait until it says ``ready``."""
    p = Proc([sys.executable, "-m", "test.replay.nodes", kind, *args], env)
    p.wait_line("ready")
    return p


def replay(args: Sequence[str], env: Mapping[str, str]) -> Proc:
    """Start ``stmot replay`` (``python -m stmot_ros.replay.cli``) with ``args``."""
    return Proc([sys.executable, "-m", "stmot_ros.replay.cli", *args], env)


def counter_args(topics: Mapping[str, str], expect: Mapping[str, int], timeout: float = TIMEOUT,
                 print_each: bool = False) -> list[str]:
    """Arguments of the counter node: ``topics`` name -> 'pkg/msg/Type[:best_effort][:transient_local]'."""
    args = [a for name, spec in topics.items() for a in ("--topic", f"{name}={spec}")]
    args += [a for name, n in expect.items() for a in ("--expect", f"{name}={n}")]
    args += ["--timeout", str(timeout)] + (["--print-each"] if print_each else [])
    return args


# -- in this process: nodes of one context, for the graph look-ups and waits ----------------------------------
BAG = Path("bags/b")  # a bag name for error messages (nothing is read)
PLAYER, CONSUMER = GraphNode("/", "player"), GraphNode("/", "consumer")


def until(done: Callable[[], bool], what: str, timeout: float = 15.0) -> None:
    """Poll ``done`` until it holds; fail naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.01)


class Graph:
    """The nodes of a test, each spun by a session of its own."""

    def __init__(self, ctx: Any, stack: contextlib.ExitStack) -> None:
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self.qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.cls = String
        self._ctx, self._stack, self._rclpy = ctx, stack, rclpy
        self.player = self.node("player")
        self.pubs = {t: self.player.create_publisher(String, t, self.qos) for t in ("/a", "/b")}

    def node(self, name: str, **kwargs: Any) -> Any:
        from stmot_ros.replay.session import RosSession

        n = self._rclpy.create_node(name, context=self._ctx, **kwargs)
        self._stack.callback(n.destroy_node)
        self._stack.enter_context(RosSession(n, shm_profile=False))
        return n

    def consumer(self, name: str = "consumer", reads: tuple[str, ...] = ("/a",), **kwargs: Any) -> Any:
        """A node publishing /out and subscribing to ``reads``, once the player's graph shows it."""
        n = self.node(name, **kwargs)
        n.create_publisher(self.cls, "/out", self.qos)
        for t in reads:
            n.create_subscription(self.cls, t, lambda _msg: None, self.qos)
        until(lambda: GraphNode("/", name) in publishers_of(self.player, "/out")
              and subscriptions_of(self.player, GraphNode("/", name)) == sorted(reads), f"{name} in the graph")
        return n

    def wait(self, consumed: tuple[str, ...] = (), **kwargs: Any) -> Any:
        """A :class:`~stmot_ros.replay.matching.SubscriberWait` of the player's publishers of /a and /b."""
        from stmot_ros.replay.matching import SubscriberWait

        return SubscriberWait(self.player, BAG, self.pubs, list(self.pubs), list(consumed), {PLAYER}, **kwargs)
