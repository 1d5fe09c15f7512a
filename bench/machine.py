"""Where the numbers come from: date, machine, CPU, cores, Python, numpy and its BLAS."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["header_lines"]

_LIBRARIES = ("frametree", "pytransform3d", "scipy", "networkx", "ruamel.yaml")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git_commit() -> str:
    repo = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=5, check=False)
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--", "frametree"],
                               capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip() or "unknown"
    return commit + (" + uncommitted frametree changes" if dirty.stdout.strip() else "")


def _blas() -> str:
    """The BLAS numpy runs on, from threadpoolctl when present, else numpy's build config."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        info = []
    else:
        info = [d for d in threadpool_info() if d.get("user_api") == "blas"]
    if info:
        return "; ".join(f"{d.get('internal_api')} {d.get('version')} ({d.get('architecture')}, "
                         f"{d.get('num_threads')} threads)" for d in info)
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{blas.get('name')} {blas.get('version')} (from numpy.show_config)"
    except Exception:  # older numpy without mode="dicts"
        return "unknown (see numpy.show_config())"


def header_lines() -> list[str]:
    """Markdown lines describing this run's machine and software."""
    env = ", ".join(f"{k}={v}" for k, v in sorted(os.environ.items()) if k.startswith("OPENBLAS")) or "none"
    libs = ", ".join(f"{name} {_version(name)}" for name in _LIBRARIES)
    return [
        f"**{datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}** · machine `{platform.machine()}` · "
        f"CPU {_cpu_model()} · {os.cpu_count()} cores · Python {platform.python_version()} · "
        f"numpy {np.__version__}",
        f"BLAS: {_blas()} · OPENBLAS environment: {env} · load average at start "
        f"{', '.join(f'{x:.2f}' for x in os.getloadavg())} (other processes share the cores)",
        f"Libraries: {libs} · frametree commit {_git_commit()}",
    ]
