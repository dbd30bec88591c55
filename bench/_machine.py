"""Describe the machine a benchmark ran on (printed with every result)."""

from __future__ import annotations

import os
import platform
import sys


def machine_info() -> str:
    """One line: CPU model, cores, Python version, OS."""
    cpu = platform.processor() or "unknown cpu"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}; {os.cpu_count()} cores; Python {sys.version.split()[0]} "
        f"({platform.python_implementation()}); {platform.system()} {platform.release()}"
    )


if __name__ == "__main__":
    print(machine_info())
