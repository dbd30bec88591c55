# ruff: noqa: PT018
"""close() under interrupts, signals and failures: the closing packets always go out (review
e3, e5, e7, e8, e9, e11). Loopback only: ThreadLink / the mock served on 127.0.0.1."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from firmware_mock import MockRobot, ThreadLink
from p2dx.errors import LinkClosed, LinkLost, P2dxError
from p2dx.exit_guard import LIVE, close_all_at_exit
from p2dx.robot import SIGTERM_EXIT, Robot
from tests.helpers import wait_for
from tests.robot.helpers import LinkWrapper

ROOT = Path(__file__).resolve().parents[2]
CLOSING = [("VEL", 0), ("RVEL", 0), ("ENABLE", 0), ("CLOSE", 1)]


def _tail(bot, n=4):
    """The last n commands, a packet resent after an interrupt counted once."""
    out: list[tuple[str, int]] = []
    for c in list(bot.commands):
        if not out or out[-1] != (c.name, c.value):
            out.append((c.name, c.value))
    return out[-n:]


def _driving():
    bot = MockRobot(profile="p2os")
    r = Robot.connect(ThreadLink(bot), handle_sigterm=False)
    r.enable_motors()
    r.set_velocity(0.2, 0.0)
    r.wait_sip()
    return bot, r


def _no_robot_threads(r):
    return not any(t.is_alive() for t in r.threads)


class _Interrupting(LinkWrapper):
    """Raises KeyboardInterrupt at the nth call close() makes into the link (a write or the
    port's close), before or after the call goes through: an interrupt at every point where
    close() touches the outside world, whatever its code looks like inside."""

    def __init__(self, inner) -> None:
        super().__init__(inner)
        self.at: int | None = None
        self.after = False
        self.calls = 0
        self.fired = False

    def _maybe(self, when_after: bool) -> None:
        if self.at is None or threading.current_thread() is not threading.main_thread():
            return
        if when_after == self.after and self.calls == self.at and not self.fired:
            self.fired = True
            raise KeyboardInterrupt

    def _call(self, fn, *args):
        if self.at is not None and threading.current_thread() is threading.main_thread():
            self.calls += 1
        self._maybe(False)
        fn(*args)
        self._maybe(True)

    def write(self, data):
        self._call(self.inner.write, data)

    def close(self):
        self._call(self.inner.close)


def _check_interrupt_at(nth: int, after: bool) -> bool:
    """One run; False once nth is past the last call close() makes."""
    bot = MockRobot(profile="p2os")
    link = _Interrupting(ThreadLink(bot))
    r = Robot.connect(link, handle_sigterm=False)
    r.enable_motors()
    r.set_velocity(0.2, 0.0)
    r.wait_sip()
    link.at, link.after = nth, after
    try:
        r.close()
    except KeyboardInterrupt:
        assert link.fired
    if not link.fired:  # past the last call: a plain close
        wait_for(lambda: _tail(bot) == CLOSING, 3.0, "closing packets")
        return False
    # the interrupted close() itself got every closing packet out before it let go
    wait_for(lambda: _tail(bot) == CLOSING, 3.0, f"closing packets (call {nth}, {after=})")
    close_all_at_exit()  # what atexit (or a second close()) does after an escaped interrupt
    assert r.closed and r not in LIVE, (nth, after)
    wait_for(lambda: _no_robot_threads(r), 3.0, f"threads to end (call {nth}, {after=})")
    wait_for(lambda: not bot.motors_enabled and not bot.is_open, 3.0, "the mock closed")
    return True


@pytest.mark.slow
@pytest.mark.parametrize("after", [False, True], ids=["before", "after"])
def test_an_interrupt_at_any_call_of_close_still_stops_and_closes(after):
    nth = 1
    while _check_interrupt_at(nth, after):
        nth += 1
    assert nth > 4  # four closing packets and the port's close were each interrupted


class _CtrlC:
    """A real SIGINT to this process ``delay_s`` s from now (what a Ctrl-C delivers).

    :meth:`settle` waits for it and then disarms it under the same lock the kill is sent
    under, so a firing thread starved past the wait (a loaded machine) can never deliver its
    SIGINT later, outside the test's ``try``, and stop the whole pytest run.
    """

    def __init__(self, delay_s: float) -> None:
        self._lock = threading.Lock()
        self._armed = True
        self.sent = False
        self._thread = threading.Thread(target=self._fire, args=(delay_s,), daemon=True)
        self._thread.start()

    def _fire(self, delay_s: float) -> None:
        time.sleep(delay_s)  # the timing being swept, not a wait for a result
        with self._lock:
            if self._armed:
                self.sent = True
                os.kill(os.getpid(), signal.SIGINT)

    def settle(self, timeout_s: float = 10.0) -> None:
        """Wait (bounded) for the SIGINT to be sent, then disarm it."""
        self._thread.join(timeout_s)
        with self._lock:
            self._armed = False


@pytest.mark.slow
def test_a_ctrl_c_at_any_moment_of_close_still_stops_and_closes():
    """Real SIGINTs swept across close(): wherever one lands, the mock ends up with the
    closing packets, motors off and the connection closed (after the exit hooks), and the
    KeyboardInterrupt reaches the caller."""
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    interrupted = 0
    sweep = 12
    for k in range(sweep):
        bot = MockRobot(profile="p2os")
        r = Robot.connect(ThreadLink(bot), handle_sigterm=False)
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        r.wait_sip()
        ctrl_c = _CtrlC(k * 0.004)  # 0..44 ms: close() joins the reader (50 ms slices)
        try:
            try:
                r.close()
            finally:
                ctrl_c.settle()  # the SIGINT lands now at the latest (or never)
                time.sleep(0)  # ... and is handled at this bytecode boundary
        except KeyboardInterrupt:
            interrupted += 1
        assert ctrl_c.sent, f"the SIGINT thread never ran (sweep {k})"
        close_all_at_exit()
        wait_for(lambda bot=bot: _tail(bot) == CLOSING, 3.0, f"closing packets (sweep {k})")
        wait_for(lambda bot=bot: not bot.motors_enabled and not bot.is_open, 3.0, "mock closed")
        assert r.closed
    assert interrupted == sweep  # and a Ctrl-C during close() is delivered, never swallowed


_SIGTERM_CHILD = """
import sys, threading, time
from p2dx.robot import Robot
r = Robot.connect(sys.argv[1])          # main thread: the SIGTERM handler is installed
r.enable_motors()
def worker():                            # the control loop on a non-daemon thread
    while True:
        try:
            r.set_velocity(0.3, 0.0); r.wait_sip(1.0)
        except Exception:
            return
threading.Thread(target=worker).start()
print("moving", flush=True)
while True:
    if sys.argv[2] == "stubborn":        # an application that swallows the SystemExit
        try:
            time.sleep(0.05)
        except SystemExit:
            print("ignored", flush=True)
    else:
        time.sleep(0.05)
"""


def _child(url, how):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", _SIGTERM_CHILD, url, how], cwd=ROOT, env=env,
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    lines: list[str] = []

    def watch():
        for line in proc.stdout:
            lines.append(line.strip())

    threading.Thread(target=watch, daemon=True).start()
    return proc, lines


@pytest.mark.slow
@pytest.mark.parametrize("how", ["plain", "stubborn"])
def test_sigterm_stops_a_robot_driven_from_a_non_daemon_thread(tcp_mock, how):
    url, bot = tcp_mock("p2os")
    proc, lines = _child(url, how)
    try:
        wait_for(lambda: "moving" in lines and bot.wheel_speeds[0] > 0.1, 20.0, "driving")
        proc.send_signal(signal.SIGTERM)
        if how == "stubborn":  # SystemExit swallowed: the second SIGTERM stops and kills
            wait_for(lambda: "ignored" in lines, 5.0, "the SystemExit to be swallowed")
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(timeout=15) == -signal.SIGTERM
        else:
            assert proc.wait(timeout=15) == SIGTERM_EXIT
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    wait_for(lambda: not bot.is_open, 3.0, "the mock to be closed")
    assert ("CLOSE", 1) in _tail(bot, 8) and not bot.motors_enabled
    wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), 3.0, "the wheels to stop")


_SIGNAL_CLOSE_CHILD = """
import signal, threading, faulthandler
from firmware_mock import MockRobot, ThreadLink
from p2dx.robot import Robot
class Cap:
    armed = False
    def write(self, direction, data, t):
        if self.armed and direction == 1 and threading.current_thread() is threading.main_thread():
            self.armed = False
            signal.raise_signal(signal.SIGALRM)   # lands while the capture lock is held
cap = Cap(); bot = MockRobot()
r = Robot.connect(ThreadLink(bot), capture=cap, handle_sigterm=False)
r.enable_motors(); r.wait_sip()
signal.signal(signal.SIGALRM, lambda s, f: r.close())
faulthandler.dump_traceback_later(10, exit=True)
cap.armed = True
try:
    r.set_velocity(0.2, 0.0)
except Exception as e:
    print("command:", type(e).__name__)
print("closed", r.closed, [(c.name, c.value) for c in list(bot.commands)[-4:]], bot.is_open)
"""


@pytest.mark.slow
def test_close_from_a_signal_handler_inside_a_library_call_does_not_deadlock():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", _SIGNAL_CLOSE_CHILD], cwd=ROOT, env=env, timeout=30,
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    assert (
        "closed True [('VEL', 0), ('RVEL', 0), ('ENABLE', 0), ('CLOSE', 1)] False" in out.stdout
    ), out.stdout + out.stderr


class _Cut(LinkWrapper):
    read_exc: BaseException | None = None

    def read(self, max_bytes, timeout_s):
        if self.read_exc is not None:
            raise self.read_exc
        return super().read(max_bytes, timeout_s)


def test_unexpected_reopen_errors_count_as_failed_attempts():
    calls = []

    def reopen():
        calls.append(1)
        raise RuntimeError("driver bug in reopen")

    link = _Cut(ThreadLink(MockRobot()))
    r = Robot.connect(
        link, reopen=reopen, reconnect_attempts=3, backoff_s=(0.05, 0.1), handle_sigterm=False
    )
    try:
        link.read_exc = LinkClosed("cut")
        wait_for(lambda: any("giving up" in e.detail for e in r.events), 10.0,
                 "reconnection to give up")
        assert len(calls) == 3
        assert [e.kind for e in r.events].count("reconnecting") == 3
    finally:
        r.close()
    assert _no_robot_threads(r)


def test_an_unexpected_read_error_is_a_link_loss():
    bot = MockRobot(profile="mobilesim")
    link = _Cut(ThreadLink(bot))
    r = Robot.connect(link, reconnect=False, handle_sigterm=False)
    try:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        r.wait_sip()
        link.read_exc = RuntimeError("non-conforming transport")
        wait_for(lambda: "link_lost" in [e.kind for e in r.events], 5.0, "the link loss")
        assert not r.connected
        with pytest.raises(LinkLost):
            r.set_velocity(0.2, 0.0)
        assert bot.velocity[0] == 0.0
    finally:
        r.close()


def test_the_deadman_retries_a_stop_whose_write_failed_unexpectedly():
    class Flaky(LinkWrapper):
        fail = 0

        def write(self, data):
            if self.fail:
                self.fail -= 1
                raise RuntimeError("flaky driver")
            super().write(data)

    bot = MockRobot(profile="p2os")
    link = Flaky(ThreadLink(bot))
    r = Robot.connect(link, deadman_s=0.2, handle_sigterm=False)
    try:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        wait_for(lambda: bot.velocity[0] > 0.0, 5.0, "the mock to drive")
        link.fail = 1  # the dead-man's VEL 0 write fails once
        wait_for(lambda: bot.velocity[0] == 0.0, 5.0, "the dead-man stop to be retried")
    finally:
        r.close()


def test_a_failed_construction_leaves_no_robot_behind(monkeypatch):
    orig = threading.Thread.start

    def start(self):
        if self.name == "p2dx-deadman":
            raise RuntimeError("can't start new thread")
        return orig(self)

    bot = MockRobot(profile="p2os")
    monkeypatch.setattr(threading.Thread, "start", start)
    with pytest.raises(RuntimeError):
        Robot.connect(ThreadLink(bot), handle_sigterm=False)
    monkeypatch.undo()
    assert not [x for x in LIVE if not x.closed]
    assert not any(t.name == "p2dx-reader" and t.is_alive() for t in threading.enumerate())
    assert ("CLOSE", 1) in _tail(bot) and not bot.is_open


def test_commands_after_close_are_refused():
    bot, r = _driving()
    r.close()
    with pytest.raises(P2dxError):
        r.set_velocity(0.1, 0.0)
