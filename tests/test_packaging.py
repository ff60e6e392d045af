"""Installation: the package list, the configs shipped inside glx, the command line."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_pyproject_lists_every_package():
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    # every folder that ships: the code's packages and the folders of data files beneath
    # them (setuptools warns of, and may leave out, a folder Python could import that is
    # not listed)
    def folders(top: Path) -> list[Path]:  # not caches or hidden ones (.ipynb_checkpoints)
        return [d for d in top.rglob("*") if d.is_dir() and d.name != "__pycache__"
                and not any(p.startswith(".") for p in d.relative_to(ROOT).parts)]

    shipped = {".".join(d.relative_to(ROOT).parts) for d in [ROOT / "glx", *folders(ROOT / "glx")]}
    shipped |= {".".join(("glx", *d.relative_to(ROOT).parts)) for d in folders(ROOT / "conf")}
    assert set(tool["packages"]) == shipped | {"glx.conf"}
    assert tool["package-dir"] == {"glx.conf": "conf"}
    assert (ROOT / "conf" / "__init__.py").is_file()


def test_configs_are_importable_as_glx_conf():
    import importlib.resources

    conf = importlib.resources.files("glx.conf")
    assert conf.joinpath("config.yaml").is_file()
    for group in ("system", "model", "method", "planner"):
        shipped = {p.name for p in conf.joinpath(group).iterdir()}
        assert shipped == {p.name for p in (ROOT / "conf" / group).glob("*.yaml")}


def _glx(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": "disable"}
    return subprocess.run([sys.executable, "-m", "glx", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=300)


def test_help_is_glx_own(tmp_path):
    proc = _glx(["--help"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert out.startswith("glx: actively learning Gaussian-process models")
    assert ("method: glob, greedy, iglob, imspe, info, mi, opax, random, reach, rhc, sepa"
            in out)
    assert "system: cartpole, dmc, double_integrator, mjcf, reacher2, reacher3" in out
    assert "resume=true hydra.run.dir=<run dir>" in out and "metrics.jsonl" in out
    assert "_target_: glx.methods.IGlob" in out  # the composed default config
    assert not list(tmp_path.iterdir())  # --help writes nothing


def test_start_up_needs_no_gpytorch():
    """gpytorch and botorch, slow to import, wait until a run's components are built and
    checked (``glx.run`` then imports the L-BFGS-B port before its first iteration), so
    that a refused configuration fails fast. That models import no system is
    ``test_structure.test_imports_only_go_down``'s."""
    code = ("import sys, glx.models, glx.build, glx.run; "
            "print(sorted(m for m in ('gpytorch', 'botorch') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "MUJOCO_GL": "disable"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"
