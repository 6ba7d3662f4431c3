"""What benchmarks and experiments record about where they ran: processor and library versions."""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def cpu_name() -> str:
    """The processor's model name (``/proc/cpuinfo``), else ``platform.processor()``.

    Returns
    -------
    str
        E.g. ``"AMD EPYC 7B13"``; ``"unknown CPU"`` when nothing says.
    """
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def versions(packages: Sequence[str]) -> str:
    """``"name version"`` of each installed distribution, comma separated.

    Parameters
    ----------
    packages : sequence of str
        Distribution names (as pip knows them).

    Returns
    -------
    str
        E.g. ``"numpy 2.3.1, numba 0.61.2"``; ``"name absent"`` for one not installed.
    """
    out = []
    for p in packages:
        try:
            out.append(f"{p} {version(p)}")
        except PackageNotFoundError:
            out.append(f"{p} absent")
    return ", ".join(out)


def machine_line(packages: Sequence[str] = ("numpy", "numba")) -> str:
    """One line on the software and machine of a run.

    Parameters
    ----------
    packages : sequence of str
        Distributions whose versions are listed.

    Returns
    -------
    str
        ``"<versions>, Python X.Y.Z; CPU: <name> (<n> cores)"``.
    """
    return (f"{versions(packages)}, Python {platform.python_version()}; CPU: {cpu_name()} "
            f"({os.cpu_count()} cores)")


__all__ = ["cpu_name", "machine_line", "versions"]
