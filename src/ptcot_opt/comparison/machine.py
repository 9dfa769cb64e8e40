"""What a results file records about the machine and the versions it ran with."""

from __future__ import annotations

import contextlib
import os
import platform
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from typing import Any

__all__ = ["machine_info"]

_PACKAGES = (
    "ptcot-opt",
    "numpy",
    "scipy",
    "casadi",
    "cvxpy",
    "clarabel",
    "matplotlib",
    "dask",
    "bluesky-simulator",
)


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:  # pragma: no cover - non-Linux
        return (
            subprocess.run(
                ["sysctl", "-n", "machdep.cpu.brand_string"],
                capture_output=True,
                text=True,
                check=False,
            ).stdout.strip()
            or platform.processor()
        )
    except OSError:  # pragma: no cover
        return platform.processor() or "unknown"


@lru_cache(maxsize=1)
def machine_info() -> dict[str, Any]:
    """CPU, core count, memory, OS, Python and package versions."""
    versions: dict[str, str | None] = {}
    for pkg in _PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    mem = None
    with contextlib.suppress(ValueError, OSError, AttributeError):
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return {
        "cpu": _cpu_name(),
        "cores": os.cpu_count(),
        "memory_gib": None if mem is None else round(mem / 2**30, 1),
        "os": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": versions["numpy"],
        "versions": versions,
    }
