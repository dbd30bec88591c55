"""The robot state in SI units, as the session publishes it once per SIP.

This is the contract between the driver and everything above it (controllers, loop,
telemetry). Units: m, s, rad, m/s, rad/s, V. Frames: see :mod:`p2dx.conventions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class RobotState:
    """One SIP, converted to SI, with the last known range of every sonar."""

    t: float
    """Clock time (s) at which the SIP was decoded."""
    seq: int
    """SIP counter since the session opened (1 = first SIP)."""
    x: float
    """Odometry x (m), accumulated across the 15-bit counter wrap."""
    y: float
    """Odometry y (m)."""
    theta: float
    """Odometry heading (rad), in (-pi, pi]."""
    v: float
    """Translational velocity (m/s), mean of the wheels."""
    omega: float
    """Rotational velocity (rad/s), CCW positive."""
    left_vel: float
    """Left wheel velocity (m/s)."""
    right_vel: float
    """Right wheel velocity (m/s)."""
    battery_v: float
    """Battery voltage (V)."""
    stall_left: bool = False
    stall_right: bool = False
    bumpers_front: int = 0
    """Front bumper input bits (bit 0 = first segment)."""
    bumpers_rear: int = 0
    motors_enabled: bool = False
    moving: bool = False
    """SIP type 0x33 (AROS/ARCOS "moving"); MobileSim always reports False."""
    sonar_range: tuple[float | None, ...] = ()
    """Last range (m) of each transducer, index = sonar number; None = no reading yet."""
    sonar_time: tuple[float | None, ...] = ()
    """Clock time (s) of each transducer's last reading; None = no reading yet."""
    sonar_new: frozenset[int] = field(default_factory=frozenset)
    """Transducers whose reading arrived in this SIP."""
    estop: bool = False
    """FLAGS bit 5: emergency stop engaged (AROS/ARCOS/MobileSim; unverified on P2OS)."""

    @property
    def stalled(self) -> bool:
        """True if either wheel reports a stall."""
        return self.stall_left or self.stall_right

    def sonar_age(self, i: int) -> float | None:
        """Age (s) of sonar ``i``'s last reading at this SIP, or None if it has none."""
        ts = self.sonar_time[i] if i < len(self.sonar_time) else None
        return None if ts is None else self.t - ts
