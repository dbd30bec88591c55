"""The ``navfusion`` command: a click group; each sub-command lives in its own module."""

from __future__ import annotations

import importlib

import click

from cli.common import setup_logging
from p2dx import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="navfusion")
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


# module name -> command attribute names (one module per job)
_COMMANDS = {
    "cli.decode_cmd": ["decode"],
    "cli.mock_cmd": ["mock"],
    "cli.robot_cmds": ["info", "drive"],
    "cli.mission_cmds": ["validate", "run", "sim", "demo", "laws", "plot"],
}

for _mod, _names in _COMMANDS.items():
    try:
        _m = importlib.import_module(_mod)
    except ModuleNotFoundError as _exc:  # TEMPORARY while the parts are being written
        if _exc.name != _mod:
            raise
        continue
    for _n in _names:
        if hasattr(_m, _n):
            cli.add_command(getattr(_m, _n))
