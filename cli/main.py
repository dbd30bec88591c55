"""The ``navfusion`` command: a click group; each sub-command lives in its own module."""

from __future__ import annotations

import click

from cli import (
    can_cmd,
    decode_cmd,
    flow_cmd,
    map_cmds,
    mission_cmds,
    mock_cmd,
    report_cmds,
    robot_cmds,
    sweep_cmds,
    teleop_cmd,
)
from cli.common import setup_logging
from p2dx import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, "-V", "--version", prog_name="navfusion")
@click.option("-v", "--verbose", count=True, help="More log output on stderr (-v, -vv, -vvv wire).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors on stderr.")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
def cli(verbose: int, quiet: bool, debug: bool) -> None:
    """Pioneer 2 DX driver, firmware mock and fused navigation.

    SI units everywhere on the command line: metres, seconds, m/s; angles and turn rates in
    degrees (deg, deg/s) where the option name says so. --port takes a device (/dev/ttyUSB0,
    COM3), socket://HOST:PORT, rfc2217://HOST:PORT, or `mock` (the built-in mock robot).
    """
    setup_logging(verbose, quiet)


# one module per job; a missing or broken module is an import error, never a missing command
for _cmd in (
    decode_cmd.decode,
    mock_cmd.mock,
    robot_cmds.info,
    robot_cmds.drive,
    teleop_cmd.teleop,
    mission_cmds.validate,
    mission_cmds.run,
    mission_cmds.sim,
    mission_cmds.demo,
    report_cmds.laws,
    report_cmds.plot,
    sweep_cmds.worlds,
    sweep_cmds.sweep,
    can_cmd.can_monitor,
    map_cmds.map_group,
    flow_cmd.flow,
):
    cli.add_command(_cmd)
