"""``navfusion flow VIDEO``: the optical-flow controller's proposals over a recorded video.

Offline and robot-free (docs/flow.md): each frame pair gives the left and right nearness
rates F_L, F_R (1/s), the points tracked per side, and the proposal omega, sigma_omega (rad/s),
or ``silent``. The video has no odometry: ``--speed`` and ``--turn-rate`` say how the camera
moved.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict

import click

from cli.common import EXIT_USAGE, fail, handle_errors
from cli.params import finite


@click.command("flow")
@click.argument("video", type=click.Path(dir_okay=False))
@click.option("--hfov-deg", type=finite(10.0, 170.0), default=120.0, show_default=True,
              help="The camera's horizontal field of view (deg).")
@click.option("--speed", type=finite(0.0, 5.0), default=0.4, show_default=True,
              help="Forward speed of the camera while recording (m/s).")
@click.option("--turn-rate", type=finite(-360.0, 360.0), default=0.0, show_default=True,
              help="Turn rate while recording (deg/s, CCW +): the de-rotation.")
@click.option("--x", "x_m", type=finite(-1.0, 1.0), default=0.2, show_default=True,
              help="Camera mounted this far ahead of the axle (m).")
@click.option("--max-frames", type=click.IntRange(1, None), default=None,
              help="Stop after this many frames.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per frame.")
@handle_errors
def flow(video: str, hfov_deg: float, speed: float, turn_rate: float, x_m: float,
         max_frames: int | None, as_json: bool) -> None:
    """Print the flow controller's proposal (v, omega, sigmas) for each frame of VIDEO.

    VIDEO is any file OpenCV reads (the `vision` extra). No robot is involved: the speed and
    turn rate say how the camera moved, since a video carries no odometry (docs/flow.md).

    \b
    Examples:
      navfusion flow corridor.avi
      navfusion flow corridor.avi --speed 0.3 --hfov-deg 90 --max-frames 50
      navfusion flow corridor.avi --json
    """
    from navfusion.flow import VisionUnavailable
    from navfusion.flow_video import video_proposals
    from navfusion.sources.camera import CameraError

    try:
        rows = video_proposals(video, hfov_rad=math.radians(hfov_deg), speed=speed,
                               turn_rate=math.radians(turn_rate), x_m=x_m,
                               max_frames=max_frames)
        if not as_json:
            click.echo(f"{'frame':>5} {'t s':>7} {'F_L 1/s':>8} {'F_R 1/s':>8} {'n_L':>4} "
                       f"{'n_R':>4}  proposal (v m/s, omega rad/s, sigma_v, sigma_omega)")
        for r in rows:
            if as_json:
                click.echo(json.dumps({**asdict(r), "v": speed}))
                continue
            fl = "-" if r.f_left is None else f"{r.f_left:.3f}"
            fr = "-" if r.f_right is None else f"{r.f_right:.3f}"
            prop = ("silent" if r.omega is None else
                    f"v {speed:.2f} (no opinion, sigma inf), omega {r.omega:+.3f} "
                    f"sigma {r.sigma_omega:.3f}")
            click.echo(f"{r.frame:5d} {r.t:7.2f} {fl:>8} {fr:>8} {r.n_left:4d} {r.n_right:4d}  "
                       f"{prop}")
    except (CameraError, VisionUnavailable) as exc:
        fail(str(exc), EXIT_USAGE)
