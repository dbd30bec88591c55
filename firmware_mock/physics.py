"""Differential-drive motion of the mock robot: setpoints, limits, true pose and odometry.

Raw firmware units at the interface (mm, mm/s, mm/s², deg, deg/s, deg/s²) because that is
what the commands carry; the true pose is kept in SI (m, rad) for the world.

Model (as P2OS / ARCOS describe their motor servers):

* Translation and rotation have separate velocity setpoints; each current velocity moves
  toward its setpoint at the acceleration limit when speeding up and at the deceleration
  limit when slowing down (or reversing), and is capped at TRANSVELMAX / ROTVELMAX.
* Position modes: MOVE (distance) and HEAD / DHEAD (heading) pick a velocity setpoint each
  step that stops at the target at the deceleration limit.
* VEL2 wheel speeds are recomposed into translation / rotation (ARCOS manual) and get the
  same limits.
* Wheel speeds: left = v - w * track / 2, right = v + w * track / 2, with the track implied by
  DiffConvFactor (rot. vel = (R - L) / 2 * DiffConvFactor rad/s, i.e. track = 2 / 0.0056 mm).
* The footprint is the model's polygon (:mod:`p2dx.footprint`: ARIA's octagon, 511 x 425 mm
  for a P2DX, 210 mm ahead of and 301 mm behind the axle); a step (translation and rotation,
  so a spin in place swings the rear corners) that would make it touch an obstacle is not
  taken: both wheels stall, current speeds drop to zero.
* Odometry integrates the wheel speeds the encoders see; with noise off it equals the
  true pose exactly (relative to the start pose).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from firmware_mock.world import Pose, World
from p2dx.footprint import Footprint, distance_to_world, footprint, placed, swing_bound
from p2dx.params import model_params


def _default_footprint() -> Footprint:
    return footprint(model_params("p2dx"))


@dataclass
class MotionLimits:
    """Firmware motion limits (raw units). Defaults: see docs/mock.md "Defaults".

    ``*_top`` are the FLASH ceilings (CONFIG TRANSVELTOP ...); the others are the working
    values a client changes with SETV / SETRV / SETA / SETRA.
    """

    trans_vel_top: int = 1500
    rot_vel_top: int = 360
    trans_acc_top: int = 2000
    rot_acc_top: int = 500
    trans_vel_max: int = 1200
    rot_vel_max: int = 300
    trans_accel: int = 300
    trans_decel: int = 300
    rot_accel: int = 100
    rot_decel: int = 100


@dataclass
class OdometryNoise:
    """Seeded odometry error: per-wheel scale error (drawn once) and per-step noise.

    ``scale_sigma``: std of the fixed relative scale error of each wheel's encoder;
    ``step_sigma``: std of the relative error of each step's wheel distance;
    ``slip_sigma``: std of relative slip of the true motion (encoders see the commanded
    wheel speed, the floor moves the robot by a slightly different amount).

    The odometry error model as MobileSim states it (applied to what the encoders report,
    the true motion is untouched; docs/localisation.md):
    ``distance_scale``: systematic relative error of the distance travelled (0.02: 1 m
    reads 1.02 m); ``rotation_scale``: the same for rotation; ``distance_sigma``: std (m)
    of the random distance error after 1 m travelled (it grows as the square root of the
    distance: a random walk); ``rotation_sigma``: std (rad) of the random heading error
    after 1 rad turned.
    """

    scale_sigma: float = 0.0
    step_sigma: float = 0.0
    slip_sigma: float = 0.0
    distance_scale: float = 0.0
    rotation_scale: float = 0.0
    distance_sigma: float = 0.0
    rotation_sigma: float = 0.0

    @property
    def enabled(self) -> bool:
        """True if any noise term is non-zero."""
        return any(v != 0.0 for v in (
            self.scale_sigma, self.step_sigma, self.slip_sigma, self.distance_scale,
            self.rotation_scale, self.distance_sigma, self.rotation_sigma))


ODOMETRY_ERROR_KEYS = ("distance_scale", "rotation_scale", "distance_sigma", "rotation_sigma")
"""The keys of a world's ``odometry_error:`` mapping and of ``navfusion mock --odometry-error``."""


def odometry_error(values: dict[str, float]) -> OdometryNoise:
    """The :class:`OdometryNoise` of an ``odometry_error`` mapping (keys: ODOMETRY_ERROR_KEYS).

    Raises:
        ValueError: an unknown key, a non-number, a scale at or below -1 or a negative sigma.
    """
    out: dict[str, float] = {}
    for k, v in values.items():
        if k not in ODOMETRY_ERROR_KEYS:
            raise ValueError(f"unknown odometry_error key {k!r} (known: "
                             f"{', '.join(ODOMETRY_ERROR_KEYS)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"odometry_error {k} must be a number, got {v!r}")
        if k.endswith("_scale") and v <= -1.0:
            raise ValueError(f"odometry_error {k} must be above -1, got {v}")
        if k.endswith("_sigma") and v < 0.0:
            raise ValueError(f"odometry_error {k} must be >= 0, got {v}")
        out[k] = float(v)
    return OdometryNoise(**out)


def _approach(cur: float, target: float, accel: float, decel: float, dt: float) -> float:
    """Move ``cur`` toward ``target``: accel when |speed| grows, decel when it shrinks."""
    if cur == target:
        return cur
    speeding_up = (cur >= 0 and target > cur) or (cur <= 0 and target < cur)
    rate = accel if speeding_up else decel
    step = rate * dt
    if target > cur:
        nxt = cur + step
        # Crossing zero while reversing: stop at zero first (decel), then accel.
        if cur < 0 < nxt and not speeding_up:
            return 0.0 if target > 0 else min(nxt, target)
        return min(nxt, target)
    nxt = cur - step
    if cur > 0 > nxt and not speeding_up:
        return 0.0 if target < 0 else max(nxt, target)
    return max(nxt, target)


@dataclass
class Drive:
    """Motor server state and integrator.

    Args:
        world: obstacles (None: empty world).
        footprint: body polygon in the robot frame (default: the P2DX's).
        track_mm: distance between the wheels (mm).
        start: true start pose.
        limits: firmware limits.
        noise: odometry noise model (off by default).
        seed: RNG seed for the noise.
        compiled: test collisions with :func:`p2dx.footprint_compiled.distance_to_world`
            (numba must be installed; the same distances bit for bit; the simulator sets it
            from ``navfusion.kernels.use_compiled``).
    """

    world: World | None = None
    footprint: Footprint = field(default_factory=_default_footprint)
    track_mm: float = 2.0 / 0.0056
    start: Pose = field(default_factory=Pose)
    limits: MotionLimits = field(default_factory=MotionLimits)
    noise: OdometryNoise = field(default_factory=OdometryNoise)
    seed: int | None = None
    compiled: bool = False

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.x, self.y, self.theta = self.start.x, self.start.y, self.start.theta
        # odometry (mm, rad) relative to the origin set at OPEN / SETO
        self.odo_x = 0.0
        self.odo_y = 0.0
        self.odo_th = 0.0
        self.enc_left = 0.0  # mm of wheel travel the encoders saw
        self.enc_right = 0.0
        self.v = 0.0  # current translational velocity, mm/s
        self.w = 0.0  # current rotational velocity, deg/s
        self.mode = "vel"  # vel | move | wheels
        self.v_set = 0.0
        self.w_set = 0.0
        self.rot_mode = "vel"  # vel | head
        self.move_left = 0.0  # mm still to travel in MOVE mode (signed)
        self.head_target = 0.0  # odometry heading target, deg
        self.stall_left = False
        self.stall_right = False
        self.bumpers_front = 0
        self.bumpers_rear = 0
        self.collisions = 0
        self._free = -1.0  # guaranteed collision-free travel left (m), < 0 = recompute
        self._last_blocked: tuple[float, float, float, float, float] | None = None
        n = self.noise
        self._scale_l = 1.0 + (self.rng.gauss(0, n.scale_sigma) if n.scale_sigma else 0.0)
        self._scale_r = 1.0 + (self.rng.gauss(0, n.scale_sigma) if n.scale_sigma else 0.0)

    # ------------------------------------------------------------------ setpoints
    def set_vel(self, v_mm_s: float) -> None:
        """VEL: translational velocity setpoint (mm/s)."""
        if self.mode == "wheels":
            self.w_set = 0.0 if self.rot_mode == "vel" else self.w_set
        self.mode = "vel"
        self.v_set = float(v_mm_s)

    def set_rvel(self, w_deg_s: float) -> None:
        """RVEL / ROTATE: rotational velocity setpoint (deg/s)."""
        if self.mode == "wheels":
            self.mode = "vel"
            self.v_set = 0.0
        self.rot_mode = "vel"
        self.w_set = float(w_deg_s)

    def set_move(self, dist_mm: float) -> None:
        """MOVE: translate ``dist_mm`` (signed) from here, stopping at the decel limit."""
        self.mode = "move"
        self.move_left = float(dist_mm)

    def set_head(self, heading_deg: float) -> None:
        """HEAD: turn to the absolute odometry heading (deg)."""
        if self.mode == "wheels":
            self.mode = "vel"
            self.v_set = 0.0
        self.rot_mode = "head"
        self.head_target = float(heading_deg)

    def set_dhead(self, delta_deg: float) -> None:
        """DHEAD: turn by ``delta_deg`` relative to the current heading."""
        self.set_head(math.degrees(self.odo_th) + delta_deg)

    def set_wheels(self, left_mm_s: float, right_mm_s: float) -> None:
        """VEL2: wheel velocities (mm/s), recomposed into translation and rotation."""
        self.mode = "wheels"
        self.rot_mode = "vel"
        self.v_set = (left_mm_s + right_mm_s) / 2.0
        self.w_set = math.degrees((right_mm_s - left_mm_s) / self.track_mm)

    def stop(self) -> None:
        """STOP: both setpoints to zero (decelerates at the limits; motors stay enabled)."""
        self.mode = "vel"
        self.rot_mode = "vel"
        self.v_set = 0.0
        self.w_set = 0.0

    def estop(self) -> None:
        """E_STOP: stop at once, overriding deceleration."""
        self.stop()
        self.v = 0.0
        self.w = 0.0

    def place(self, pose: Pose) -> None:
        """SIM_SET_POSE / SIM_RESET: the true pose jumps to ``pose`` (m, rad); odometry and
        velocities are left alone, as in the simulators."""
        self.x, self.y, self.theta = pose.x, pose.y, math.remainder(pose.theta, math.tau)
        self._free = -1.0
        self._last_blocked = None

    def reset_odometry(self) -> None:
        """SETO / OPEN: odometry origin at the current pose."""
        self.odo_x = self.odo_y = self.odo_th = 0.0
        if self.rot_mode == "head":
            self.rot_mode = "vel"
            self.w_set = 0.0

    # ------------------------------------------------------------------ integration
    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Current (left, right) wheel velocities, mm/s."""
        half = math.radians(self.w) * self.track_mm / 2.0
        return self.v - half, self.v + half

    @property
    def moving(self) -> bool:
        """True while either velocity is non-zero."""
        return self.v != 0.0 or self.w != 0.0

    def _targets(self, enabled: bool) -> tuple[float, float]:
        lim = self.limits
        if not enabled:
            return 0.0, 0.0
        vmax, wmax = float(lim.trans_vel_max), float(lim.rot_vel_max)
        if self.mode == "move":
            d = self.move_left
            if abs(d) < 0.5:
                vt = 0.0
            else:
                vt = math.copysign(min(vmax, math.sqrt(2.0 * lim.trans_decel * abs(d))), d)
        else:
            vt = max(-vmax, min(vmax, self.v_set))
        if self.rot_mode == "head":
            err = (self.head_target - math.degrees(self.odo_th) + 180.0) % 360.0 - 180.0
            if abs(err) < 0.2:
                wt = 0.0
            else:
                wt = math.copysign(min(wmax, math.sqrt(2.0 * lim.rot_decel * abs(err))), err)
        else:
            wt = max(-wmax, min(wmax, self.w_set))
        return vt, wt

    def step(self, dt: float, enabled: bool, halted: bool = False) -> None:
        """Advance ``dt`` seconds. ``enabled``: motors on; ``halted``: watchdog stop."""
        if halted or not enabled:
            vt = wt = 0.0
        elif self.mode != "move" and self.rot_mode != "head":
            # velocity modes (the common case), as _targets computes it
            lim = self.limits
            vmax, wmax = float(lim.trans_vel_max), float(lim.rot_vel_max)
            vt = max(-vmax, min(vmax, self.v_set))
            wt = max(-wmax, min(wmax, self.w_set))
        else:
            vt, wt = self._targets(enabled)
        if not enabled:
            # Motors off: the wheels are not driven; model it as an immediate stop.
            self.v = self.w = v = w = 0.0
        else:
            v, w = self.v, self.w
            if v != vt:
                lim = self.limits
                self.v = v = _approach(v, vt, lim.trans_accel, lim.trans_decel, dt)
            if w != wt:
                lim = self.limits
                self.w = w = _approach(w, wt, lim.rot_accel, lim.rot_decel, dt)
        if v == 0.0 and w == 0.0:
            if vt == 0.0 and wt == 0.0:
                self.stall_left = self.stall_right = False
            return
        half = math.radians(w) * self.track_mm / 2.0  # as wheel_speeds
        self._integrate((v - half) * dt, (v + half) * dt)

    def _integrate(self, dl_mm: float, dr_mm: float) -> None:
        n = self.noise
        # true motion (slip: the floor moves the robot a bit differently than the wheels)
        tl, tr = dl_mm, dr_mm
        if n.slip_sigma:
            tl *= 1.0 + self.rng.gauss(0, n.slip_sigma)
            tr *= 1.0 + self.rng.gauss(0, n.slip_sigma)
        track = self.track_mm
        ds = (tl + tr) / 2000.0  # m
        dth = (tr - tl) / track
        theta = self.theta
        mid = theta + dth / 2.0
        x, y = self.x, self.y
        nx = x + ds * math.cos(mid)
        ny = y + ds * math.sin(mid)
        if self.world is not None:
            # free-travel budget first (the common case), then the full test
            self._free -= swing_bound(self.footprint, ds, dth)
            if self._free <= 0.0 and self._blocked(nx, ny, theta + dth):
                self.v = self.w = 0.0
                self.stall_left = self.stall_right = True
                self.collisions += 1
                return
        self.x, self.y = nx, ny
        self.theta = math.remainder(theta + dth, math.tau)
        self.stall_left = self.stall_right = False
        # odometry: what the encoders saw
        el, er = dl_mm * self._scale_l, dr_mm * self._scale_r
        if n.step_sigma:
            el *= 1.0 + self.rng.gauss(0, n.step_sigma)
            er *= 1.0 + self.rng.gauss(0, n.step_sigma)
        self.enc_left += el
        self.enc_right += er
        ods = (el + er) / 2.0
        odth = (er - el) / track
        if n.distance_scale or n.distance_sigma or n.rotation_scale or n.rotation_sigma:
            ods, odth = self._odometry_error(ods, odth)
        oth = self.odo_th
        omid = oth + odth / 2.0
        self.odo_x += ods * math.cos(omid)
        self.odo_y += ods * math.sin(omid)
        self.odo_th = math.remainder(oth + odth, math.tau)
        if self.mode == "move":
            self.move_left -= ods

    def _odometry_error(self, ods_mm: float, odth: float) -> tuple[float, float]:
        """The encoders' step (mm, rad) with the scale and random-walk errors applied."""
        n = self.noise
        ods_mm *= 1.0 + n.distance_scale
        odth *= 1.0 + n.rotation_scale
        if n.distance_sigma and ods_mm:
            # variance per step proportional to the distance: sigma after 1 m, as a random walk
            sd_m = n.distance_sigma * math.sqrt(abs(ods_mm) / 1000.0)
            ods_mm += 1000.0 * self.rng.gauss(0.0, sd_m)
        if n.rotation_sigma and odth:
            odth += self.rng.gauss(0.0, n.rotation_sigma * math.sqrt(abs(odth)))
        return ods_mm, odth

    def clearance_at(self, x: float, y: float, theta: float) -> float:
        """Distance (m) from the footprint at the pose to the nearest obstacle (inf if none)."""
        world = self.world
        if world is None:
            return math.inf
        if self.compiled:
            from p2dx.footprint_compiled import distance_to_world as compiled_distance

            return compiled_distance(self.footprint, x, y, theta, world.segments, world.circles)
        return distance_to_world(self.footprint, x, y, theta, world.segments, world.circles)

    def _blocked(self, nx: float, ny: float, nth: float) -> bool:
        """Collision test of the footprint at (nx, ny, nth) once the free-travel budget is spent.

        ``_free`` is the motion (m, :func:`p2dx.footprint.swing_bound`: translation plus r_max
        times rotation) guaranteed collision-free since the last full test (the footprint's
        clearance then); the caller spends it step by step.
        """
        world = self.world
        assert world is not None
        key = (nx, ny, nth, self.x, self.y, self.theta)
        if key == self._last_blocked:
            # pressed against an obstacle, pushing the same way as the last step: same answer
            # (and the bumper bits it set are still set)
            self._free = -1.0
            return True
        d = self.clearance_at(nx, ny, nth)
        if d > 0.0:
            self._free = d
            self.bumpers_front = self.bumpers_rear = 0
            self._last_blocked = None
            return False
        self._free = -1.0
        if self.clearance_at(self.x, self.y, self.theta) <= 0.0:
            return False  # placed in contact (a start pose): any step may leave
        # contact bearing in the robot frame -> bumper segment bits (5 front, 5 rear)
        px, py = self._contact_point(nx, ny, nth)
        bearing = math.remainder(math.atan2(py - self.y, px - self.x) - self.theta, math.tau)
        if abs(bearing) <= math.pi / 2:
            seg = min(4, int((math.pi / 2 - bearing) / (math.pi / 5)))  # 0 = left .. 4 = right
            self.bumpers_front |= 1 << seg
        else:
            b = math.remainder(bearing - math.pi, math.tau)  # 0 = straight back
            seg = min(4, max(0, int((b + math.pi / 2) / (math.pi / 5))))
            self.bumpers_rear |= 1 << seg
        self._last_blocked = key
        return True

    def _contact_point(self, nx: float, ny: float, nth: float) -> tuple[float, float]:
        """The obstacle point nearest the footprint's corners at the blocked pose (m)."""
        world = self.world
        assert world is not None
        best = (math.inf, nx, ny)
        for ax, ay in placed(self.footprint, nx, ny, nth):
            d, px, py = world.clearance(float(ax), float(ay))
            if d < best[0]:
                best = (d, px, py)
        return best[1], best[2]
