"""Every mistake is one line, exit status 2, with nothing left behind — the table of bad
inputs in docs/usage.md is this test's output.

Each input runs through ``python -m glx``'s entry point (``glx.__main__.cli``) in an
empty directory, all of them one after the other in one child process: a subprocess per
input paid a fresh import of torch, about 5 s apiece on a slow CI machine (28 inputs,
300 s of the whole suite's time). ``tests/test_reliability.py`` runs refusals as
separate ``python -m glx`` commands. ``docs/usage.md``
holds the table in its block ``bad-inputs`` (``<!-- bad-inputs:begin -->`` ...
``<!-- bad-inputs:end -->``); the test fails if it is out of date, and
``GLX_WRITE_DOCS=1 pytest tests/test_bad_inputs.py`` writes it anew.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from glx.study.blocks import write_block

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}
USAGE = ROOT / "docs" / "usage.md"
BAD_XML = "<mujoco><worldbody><body><joint type='hinge' foo='1'/></body></worldbody></mujoco>"
FREE_XML = ("<mujoco><worldbody><body name='torso'><freejoint/><geom size='0.1'/></body>"
            "</worldbody><actuator/></mujoco>")
OWN_METHOD = "defaults:\n  - iglob\n  - _self_\nM: 5\n"
#: (what it is, the command line's arguments); ``{dir}`` is the test's directory
INPUTS = [
    ("an unknown option", ["method=iglbo"]),
    ("an unknown option in a sweep", ["-m", "method=random,iglbo"]),
    ("an unknown key", ["sytem=dmc"]),
    ("an unknown nested key", ["model.taget=delta"]),
    ("a misspelt setting of the chosen method", ["method=mi", "method.n_refrence=64"]),
    ("an unknown option beside an own config folder",
     ["--config-dir", "{dir}/conf", "method=mien"]),
    ("a value of the wrong type", ["n_iter=two"]),
    ("a non-positive count", ["n_iter=0"]),
    ("horizons that do not add up", ["method=glob", "method.M=20", "method.T=5"]),
    ("a rollout too short for the horizons", ["method=glob", "rollout_length=8"]),
    ("a horizon below 1", ["method.M=0"]),
    ("a NaN in x0", ["system.x0=[0,0,nan,0]"]),
    ("an infinite box bound", ["system.box_high=[20,10,3.14,inf]"]),
    ("a bound that is no number", ["system.box_high=[20,10,3.14,.inf]"]),
    ("u_min >= u_max", ["system.u_max=-1.0"]),
    ("an unknown model target", ["model.target=bogus"]),
    ("an unknown objective", ["objective=bogus"]),
    ("no restarts", ["planner.restarts=0"]),
    ("an MJCF file that does not exist", ["system=mjcf", "system.xml_path={dir}/none.xml"]),
    ("an MJCF file that does not parse", ["system=mjcf", "system.xml_path={dir}/bad.xml"]),
    ("an MJCF model with a free joint", ["system=mjcf", "system.xml_path={dir}/free.xml"]),
    ("x0_qpos beyond a joint's range", ["system=mjcf", "system.xml_path=reacher2",
                                        "system.x0_qpos=[0,3.5]"]),
    ("a NaN velocity limit", ["system=mjcf", "system.xml_path=reacher3",
                              "system.velocity_limit=nan"]),
    ("an unknown dm_control task", ["system=dmc", "system.task=cartpole/nope"]),
    ("a dm_control task glx cannot run", ["system=dmc", "system.task=humanoid/stand"]),
    ("resume=true where there is no run", ["resume=true", "hydra.run.dir={dir}/nothing"]),
    ("resume= a dir that is no run dir", ["resume={dir}"]),
    ("a resume mode that is neither a mode nor a dir", ["resume=maybe"]),
]


#: run in one child process: each input through ``glx.__main__.cli`` in its own empty
#: directory, its exit status and stderr written to a JSON file (Hydra configures
#: logging and global state per run, which must not touch pytest's own process)
DRIVER = """
import contextlib, io, json, os, sys
from glx.__main__ import cli
jobs, target, out = json.load(open(sys.argv[1])), sys.argv[2], []  # cli sets sys.argv
for args, work in jobs:
    os.chdir(work)
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            cli(args)
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    out.append((code, stderr.getvalue()))
json.dump(out, open(target, "w"))
"""


def _run_all(inputs: list[list[str]], root: Path) -> list[tuple[int, list[str], list[str]]]:
    """``(exit status, stderr's lines, what was left in the cwd)`` per input."""
    jobs = []
    for k, args in enumerate(inputs):
        where = root / f"bad{k}"
        (where / "cwd").mkdir(parents=True)
        (where / "bad.xml").write_text(BAD_XML)
        (where / "free.xml").write_text(FREE_XML)
        (where / "conf/method").mkdir(parents=True)
        (where / "conf/method/mine.yaml").write_text(OWN_METHOD)
        jobs.append(([a.replace("{dir}", str(where)) for a in args], str(where / "cwd")))
    (root / "jobs.json").write_text(json.dumps(jobs))
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(root / "jobs.json"),
                           str(root / "said.json")], env=ENV, timeout=600, text=True,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out, said = [], json.loads((root / "said.json").read_text())
    for (code, stderr), (_, work) in zip(said, jobs, strict=True):
        left = sorted(str(p.relative_to(work)) for p in Path(work).rglob("*"))
        out.append((code, [ln for ln in stderr.splitlines() if ln.strip()], left))
    return out


def _table(rows: list[tuple[str, list[str], str]]) -> str:
    out = ["| mistake | command | what glx says (exit status 2, nothing written) |",
           "|---|---|---|"]
    for what, args, line in rows:
        shown = " ".join(args).replace("{dir}", "DIR").replace("|", "\\|")
        said = line.replace("DIR/", "…/").replace("|", "\\|")
        out.append(f"| {what} | `python -m glx {shown}` | `{said}` |")
    return "\n".join(out)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("bad")
    out = []
    for k, ((what, args), (code, lines, left)) in enumerate(
            zip(INPUTS, _run_all([args for _, args in INPUTS], root), strict=True)):
        said = lines[-1] if lines else ""
        out.append((what, args, code, lines, left, said.replace(str(root / f"bad{k}"), "DIR")))
    return out


@pytest.mark.parametrize("index", range(len(INPUTS)), ids=[w for w, _ in INPUTS])
def test_each_mistake_is_one_line_exit_2_and_leaves_nothing(outcomes, index):
    what, args, code, lines, left, _ = outcomes[index]
    assert code == 2, (args, code, lines)
    assert len(lines) == 1 and lines[0].startswith("glx: error: "), lines
    assert not left, f"{args} left {left}"


def test_an_own_config_folder_is_searched_by_the_checks(tmp_path):
    """``--config-dir`` and ``hydra.searchpath`` add options the checks must know."""
    from glx.cli import CliError, check_overrides

    (tmp_path / "method").mkdir()
    (tmp_path / "method/mine.yaml").write_text(OWN_METHOD)
    check_overrides(["--config-dir", str(tmp_path), "method=mine"])
    check_overrides([f"hydra.searchpath=[file://{tmp_path}]", "method=mine"])
    with pytest.raises(CliError, match="method is one of .*mine"):
        check_overrides(["--config-dir", str(tmp_path), "method=mien"])


def test_the_docs_table_is_this_tests_output(outcomes):
    table = _table([(what, args, said) for what, args, _, _, _, said in outcomes])
    if os.environ.get("GLX_WRITE_DOCS"):
        write_block(USAGE, "bad-inputs", [table])
        return
    current = USAGE.read_text().split("<!-- bad-inputs:begin -->", 1)[1].split(
        "<!-- bad-inputs:end -->", 1)[0].strip()
    assert current == table, ("the table of bad inputs in docs/usage.md is out of date: "
                              "run GLX_WRITE_DOCS=1 pytest tests/test_bad_inputs.py")
