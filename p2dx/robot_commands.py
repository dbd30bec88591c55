"""The commands of a :class:`~p2dx.robot.Robot` in SI units (m, m/s, rad, rad/s) and the
simulator-only ones (SIM_STAT, SIM_SET_POSE, SIM_RESET): each is checked, then queued on the
session under the robot's lock; a link that is down refuses it (:class:`~p2dx.errors.LinkLost`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from p2dx.errors import CommandError, LinkLost, P2dxError
from p2dx.protocol.commands import Cmd, encode_command, encode_sim_set_pose
from p2dx.session import Session
from p2dx.simulator import simulator_name


class RobotCommands:
    """The command side of :class:`~p2dx.robot.Robot` (a mixin over its session and lock)."""

    # ------------------------------------------------------------------ commands (SI)
    def _command(self, fn: Callable[[Session, float], None]) -> None:
        with self._lock:
            if self._closed:
                raise P2dxError(f"robot on {self.description} is closed")
            s = self._session
            if not s.link_up:
                raise LinkLost(f"link to {self.description} is down; command not sent")
            now = self._clock.now()
            s.touch(now)
            fn(s, now)
            self._flush()
        self._kick_safety()  # motion may have started: the dead-man timer recomputes

    def enable_motors(self) -> None:
        """ENABLE 1. Never done implicitly; needed again after every reconnect."""
        self._command(lambda s, t: s.enable(True))

    def disable_motors(self) -> None:
        """ENABLE 0 (the held velocity is forgotten)."""
        self._command(lambda s, t: s.enable(False))

    def check_velocity(self, v_m_s: float, omega_rad_s: float) -> None:
        """Raise :class:`~p2dx.errors.CommandError` if ``set_velocity(v, ω)`` would be refused
        for its limits (m/s, rad/s); sends nothing and ignores whether the motors are enabled."""
        with self._lock:
            self._session.check_velocity(v_m_s, omega_rad_s)

    def _kick_safety(self) -> None:
        if self._safety_idle:
            self._kick.set()

    def set_velocity(self, v_m_s: float, omega_rad_s: float) -> None:
        """Drive at ``v_m_s`` (m/s, + forward) and ``omega_rad_s`` (rad/s, + CCW).

        Sent as VEL (mm/s) + RVEL (deg/s), or VEL2 if the robot was connected with
        ``vel2=True``. Re-sent every 500 ms while held; call it at least every ``deadman_s``
        or the dead-man stops the robot. Out-of-range values raise
        :class:`~p2dx.errors.CommandError` (never clipped).
        """
        self._command(lambda s, t: s.velocity(v_m_s, omega_rad_s, t))

    def stop(self) -> None:
        """VEL 0 + RVEL 0 (decelerate to a stop; motors stay enabled)."""
        self._command(lambda s, t: s.stop(t))

    def e_stop(self) -> None:
        """E_STOP: stop at once, overriding the deceleration limits."""
        self._command(lambda s, t: s.e_stop(t))

    def set_heading(self, theta_rad: float) -> None:
        """HEAD: turn to the absolute heading ``theta_rad`` (rad, odometry frame, CCW +).

        Dead-man: while it runs, keep calling (``wait_sip``, any command or ``keepalive``) at
        least every ``deadman_s``, or the robot is stopped (VEL 0 + RVEL 0)."""
        self._command(lambda s, t: s.heading(theta_rad))

    def turn(self, delta_rad: float) -> None:
        """DHEAD: turn by ``delta_rad`` (rad, + CCW) relative to the current heading (dead-man
        as for :meth:`set_heading`)."""
        self._command(lambda s, t: s.heading(delta_rad, relative=True))

    def move(self, distance_m: float) -> None:
        """MOVE: translate ``distance_m`` (m, + forward) at the SETV speed.

        Dead-man: the firmware completes the move on its own, so the application must keep
        calling (``wait_sip`` each cycle, any command or ``keepalive``) at least every
        ``deadman_s`` until it ends, or the robot is stopped (VEL 0 + RVEL 0)."""
        self._command(lambda s, t: s.move(distance_m))

    def set_accel(
        self, linear_m_s2: float | None = None, angular_rad_s2: float | None = None
    ) -> None:
        """SETA / SETRA (positive): acceleration limits in m/s² and rad/s²."""
        self._command(lambda s, t: s.accel(linear_m_s2, angular_rad_s2, decel=False))

    def set_decel(
        self, linear_m_s2: float | None = None, angular_rad_s2: float | None = None
    ) -> None:
        """SETA / SETRA (negative): deceleration limits in m/s² and rad/s² (give magnitudes)."""
        self._command(lambda s, t: s.accel(linear_m_s2, angular_rad_s2, decel=True))

    def set_max_speed(self, v_m_s: float | None = None, omega_rad_s: float | None = None) -> None:
        """SETV / SETRV: maximum speeds (m/s, rad/s); set_velocity is then checked against them."""
        self._command(lambda s, t: s.max_speeds(v_m_s, omega_rad_s))

    def reset_odometry(self) -> None:
        """SETO: odometry back to (0, 0, 0) on the robot and in the client.

        SIPs already on the wire still carry the old counters: the pose changes to the new
        origin at the first SIP that shows the reset (usually the next one or two;
        :attr:`odometry_reset_pending` until then), never by a spurious counter wrap."""
        self._command(lambda s, t: s.reset_odometry())

    def sonar(self, on: bool) -> None:
        """SONAR 1 / SONAR 0: all sonar on or off."""
        self._command(lambda s, t: s.sonar(on))

    # ------------------------------------------------------------------ simulators only
    @property
    def simulator(self) -> str | None:
        """The simulator's name if the robot is one that obeys SIM_STAT / SIM_SET_POSE /
        SIM_RESET (MobileSim, AMRISim, the navfusion mock: :mod:`p2dx.simulator`), else None."""
        with self._lock:
            return simulator_name(self._result.identity, self._session.config)

    @property
    def sim_truth(self) -> dict[str, Any] | None:
        """The last SIMSTAT in SI (:func:`p2dx.convert.simstat_si`: ``true_pose`` [x m, y m,
        theta rad] in the simulator's map frame, ``t`` its clock time in s), or None before
        the first one (ask with :meth:`request_sim_stat`)."""
        with self._lock:
            return self._session.sim_truth

    @property
    def sim_stat_streaming(self) -> bool:
        """True after ``request_sim_stat(2)`` (a SIMSTAT before every SIP, asked again after a
        reconnection), until ``request_sim_stat(0)``."""
        return self._sim_stat_mode == 2

    def _sim(self, what: str, packet: bytes, reset: bool = False) -> None:
        if self.simulator is None:
            raise CommandError(
                f"{what} is a simulator command and {self.description} is not a simulator "
                "(its CONFIG serial is not SIM): nothing sent"
            )

        def queue(s: Session, t: float) -> None:
            s.sim_command(packet)
            if reset:
                s.converter.reset_odometry()

        self._command(queue)

    def request_sim_stat(self, mode: int = 2) -> None:
        """SIM_STAT: SIMSTAT packets (true pose) 0 = stop, 1 = one, 2 = before every SIP (asked
        again after a reconnection).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_STAT", encode_command(Cmd.SIM_STAT, mode))
        if mode != 1:  # SIM_STAT 1 leaves streaming as it was
            self._sim_stat_mode = mode  # repeated after a reconnection

    def sim_set_pose(self, x_m: float, y_m: float, theta_rad: float) -> None:
        """SIM_SET_POSE: move the simulated robot to (x m, y m, theta rad) in the simulator's
        map frame (sent as whole mm and degrees). Odometry is not changed (follow with
        :meth:`reset_odometry` to start it there).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_SET_POSE", encode_sim_set_pose(
            round(x_m * 1000.0), round(y_m * 1000.0), round(math.degrees(theta_rad))))

    def sim_reset(self) -> None:
        """SIM_RESET: the simulated robot back to its start pose (a map's home), odometry to
        (0, 0, 0) on the robot and in the client (re-origined as after SETO).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_RESET", encode_command(Cmd.SIM_RESET), reset=True)
