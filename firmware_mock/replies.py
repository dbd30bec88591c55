"""The mock firmware's replies: SIP, CONFIG, ENCODER and IO packets built from its state.

Pure functions of a :class:`~firmware_mock.controller.MockRobot` (read only). The SIP goes
through p2dx's own layout (:func:`p2dx.protocol.sip.pack_sip`), so the mock and the decoder
cannot disagree on the format; every wire constant comes from p2dx.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from p2dx.protocol.commands import BAUD_CODES
from p2dx.protocol.packet import frame
from p2dx.protocol.simstat import SimStat, encode_simstat
from p2dx.protocol.sip import (
    IO_TYPE,
    SIP_MOVING,
    SIP_STOPPED,
    THPOS_UNITS,
    Config,
    Sip,
    encode_config,
    encode_encoder,
    pack_sip,
)

if TYPE_CHECKING:
    from firmware_mock.controller import MockRobot

ENCODER_TICKS_PER_MM = 76.0
"""P2DX: 500-line encoders x4, 19.7:1 gearing, 165 mm wheels."""


def config_packet(robot: MockRobot) -> bytes:
    """The CONFIG (0x20) reply as a wire packet."""
    lim, pr = robot.limits, robot.profile
    cfg = dict(
        robot_type=robot.robot_class, subtype=robot.subclass, serial_number=pr.serial,
        four_mots=0, rot_vel_top=lim.rot_vel_top, trans_vel_top=lim.trans_vel_top,
        rot_acc_top=lim.rot_acc_top, trans_acc_top=lim.trans_acc_top, pwm_max=500,
        name=robot.name, sip_cycle=100, host_baud=BAUD_CODES.get(robot.baud, 0),
        aux1_baud=0, gripper=0, front_sonar=1, rear_sonar=1, low_battery=110,
        rev_count=16570, watchdog=round(robot.watchdog_s * 1000), p2mpacs=0,
        stall_val=400, stall_count=200, joy_vel=300, joy_rvel=40,
        rot_vel_max=lim.rot_vel_max, trans_vel_max=lim.trans_vel_max,
        rot_accel=lim.rot_accel, rot_decel=lim.rot_decel, rot_kp=40, rot_kv=20, rot_ki=0,
        trans_accel=lim.trans_accel, trans_decel=lim.trans_decel, trans_kp=40,
        trans_kv=30, trans_ki=0,
    )
    if pr.extended_config:
        cfg.update(
            front_bumps=0, rear_bumps=0, charger=0, sonar_cycle=40, autobaud=2,
            has_gyro=0, drift_factor=0, aux2_baud=0, aux3_baud=0, ticks_mm=0,
            shutdown_volts=0, version=pr.version, gyro_cw=0, gyro_ccw=0,
            kinematics_delay=0, lat_vel_top=0, lat_acc_top=0, lat_vel_max=0, lat_accel=0,
            lat_decel=0, charge_threshold=0,
        )
    return encode_config(Config(**cfg))


SIMSTAT_INTERVAL_MS = 100
"""The SIMSTAT loop intervals (simulated, real, last) the mock reports: its SIP cycle (ms)."""


def simstat_packet(robot: MockRobot) -> bytes:
    """The SIMSTAT (0x62) packet as AMRISim writes it: two reserved NULs, flags 0 (no
    georeference, no odometry-error model), the loop intervals, the true pose (x, y mm
    truncated toward zero, z 0, theta whole degrees), no geoposition (0, 0, 0, -1) and a
    zero odometry error."""
    d = robot.drive
    deg = math.degrees(math.remainder(d.theta, math.tau))
    th = int(math.copysign(math.floor(abs(deg) + 0.5), deg))  # ArMath::roundInt: half away
    return encode_simstat(SimStat(
        flags=0, sim_interval_ms=SIMSTAT_INTERVAL_MS, real_interval_ms=SIMSTAT_INTERVAL_MS,
        last_interval_ms=SIMSTAT_INTERVAL_MS, x_mm=int(d.x * 1000.0), y_mm=int(d.y * 1000.0),
        z_mm=0, th_deg=th, lat_e7=0, lon_e7=0, alt_cm=0, gps_dop_x100=-1,
        odom_error_x_e7=0, odom_error_y_e7=0, odom_error_th_e7=0,
    ))


def encoder_packet(robot: MockRobot) -> bytes:
    """The ENCODER (0x90) packet: both wheels' tick counters (int32, wrapping)."""
    d = robot.drive

    def i32(v: float) -> int:
        return (int(round(v)) + 2**31) % 2**32 - 2**31

    return encode_encoder(i32(d.enc_left * ENCODER_TICKS_PER_MM),
                          i32(d.enc_right * ENCODER_TICKS_PER_MM))


def io_packet(robot: MockRobot) -> bytes:
    """The IO (0xF0) packet: DIGIN all high, DIGOUT as set, five zero analog inputs."""
    body = bytes((IO_TYPE, 1, 0xFF, 1, robot.digout, 5)) + b"\x00\x00" * 5
    return frame(body)


def build_sip(robot: MockRobot, sonar: tuple[tuple[int, int], ...]) -> Sip:
    """The SIP the firmware would send now with these sonar readings, as a dataclass."""
    head, tail, ext = sip_values(robot)
    if ext is None:
        return Sip(*head, sonar, *tail)
    return Sip(*head, sonar, *tail, *ext)


def sip_packet(robot: MockRobot, sonar: tuple[tuple[int, int], ...]) -> bytes:
    """``encode_sip(build_sip(robot, sonar))``, byte for byte, without the dataclass."""
    head, tail, ext = sip_values(robot)
    return pack_sip(head, sonar, tail, ext or ())


def sip_values(
    robot: MockRobot,
) -> tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...] | None]:
    """SIP fields in wire order: (TYPE .. COMPASS), (GRIP_STATE .. DIGOUT), extended tail
    (BATTERYX10 .. STATE_OF_CHARGE, if the profile sends it) or None."""
    d, pr, p = robot.drive, robot.profile, robot.params
    xpos = int(round(d.odo_x / p.dist_conv_factor)) & 0xFFFF
    ypos = int(round(d.odo_y / p.dist_conv_factor)) & 0xFFFF
    th = int(round(d.odo_th / (2 * math.pi / THPOS_UNITS))) % THPOS_UNITS
    if pr.thpos_signed and th >= THPOS_UNITS // 2:
        th -= THPOS_UNITS
    left, right = d.wheel_speeds
    stall = (
        (1 if d.stall_left else 0) | ((d.bumpers_rear & 0x1F) << 1)
        | (0x100 if d.stall_right else 0) | ((d.bumpers_front & 0x1F) << 9)
    )
    flags = (1 if robot.motors_enabled else 0) | (0x1E if robot.sonar_on else 0)
    if robot.estopped:
        flags |= 0x20
    if not pr.sip_type_fixed:
        sip_type = SIP_MOVING if d.moving else SIP_STOPPED
        if d.rot_mode == "head":
            control = int(round(math.radians(d.head_target) / (2 * math.pi / THPOS_UNITS)))
            control %= THPOS_UNITS
        else:
            control = th
    else:
        sip_type, control = SIP_STOPPED, 0
    ext = None
    if pr.extended_sip:
        # battery_x10, charge_state, rotvel, fault_flags, latvel, temperature, soc
        ext = (int(round(robot.battery_v * 10)), 0, int(round(d.w * 10)), 0, 0, -127, 0)
    vc = p.vel_conv_factor
    head = (
        sip_type, xpos, ypos, th, int(round(left / vc)), int(round(right / vc)),
        min(255, int(round(robot.battery_v * 10))), stall, control, flags, 0,
    )
    # grip_state, anport, analog, digin, digout
    tail = (0, pr.anport, 0, 0xFF, robot.digout)
    return head, tail, ext
