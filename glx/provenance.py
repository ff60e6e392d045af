"""What made a run: the code, the libraries and the machine of each of its launches.

A record is reproduced bit for bit on the machine and code that made it; another CPU
rounds the linear algebra differently and a run then parts from its record
(docs/design.md), so ``run.json`` says what made every launch of a run.
"""

from __future__ import annotations

import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import torch


def this_launch(after_iteration: int = 0) -> dict[str, Any]:
    """What makes this launch of a run: glx's version and git commit (where glx runs from
    a checkout, ``+`` after it where its code or configs differ from the commit; '' from
    an installed wheel), torch's version, the CPU, and the iteration the launch continues
    after (0: a fresh start)."""
    root = Path(__file__).resolve().parent.parent

    def git(*args: str) -> subprocess.CompletedProcess | None:
        try:
            return subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                  text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None

    head = git("rev-parse", "--short=12", "HEAD") if (root / "pyproject.toml").is_file() \
        else None  # an installed wheel: no checkout of glx's own
    commit = ""
    if head is not None and head.returncode == 0:
        changed = git("diff", "--quiet", "HEAD", "--", "glx", "conf")
        commit = head.stdout.strip() + ("+" if changed is None or changed.returncode else "")
    try:
        glx_version = version("glx")
    except PackageNotFoundError:
        glx_version = ""
    cpu = platform.processor() or platform.machine()
    info = Path("/proc/cpuinfo")
    if info.is_file():
        names = [line.split(":", 1)[1].strip() for line in info.read_text().splitlines()
                 if line.startswith("model name")]
        cpu = names[0] if names else cpu
    return {"after_iteration": int(after_iteration), "glx": glx_version, "commit": commit,
            "torch": torch.__version__, "cpu": cpu, "python": platform.python_version()}
