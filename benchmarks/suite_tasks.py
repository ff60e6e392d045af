"""Every dm_control suite task glx runs, timed: the table of suite tasks in docs/usage.md.

    python benchmarks/suite_tasks.py [--n-iter 2] [--method iglob] [--out DIR]

Runs ``python -m glx system=dmc system.task=<task> method=<method> n_iter=<n>`` for
each task of ``system.task=list`` with the ``system=dmc`` defaults (41 actions per
iteration, velocity limits estimated from the model), one run at a time (nothing
else should run on the machine), and writes ``benchmarks/results/suite_tasks.md``
and the block ``suite`` of ``docs/usage.md`` (``--docs``):
per task the GP-state dimension, the estimated velocity limits, the in-loop
seconds per iteration (median over the iterations) and the final one-step RMSE of
the velocities beside the RMS of the box's velocity range. A task whose run dir
already holds all iterations is not run again (the benchmark resumes).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from glx.outputs import RunDir, is_complete
from glx.study.blocks import write_block

ROOT = Path(__file__).resolve().parents[1]


def tasks() -> list[str]:
    from glx.systems.dmc import supported_tasks

    return supported_tasks()


def run_task(out: Path, task: str, method: str, n_iter: int) -> None:
    run_dir = out / task.replace("/", "_")
    if is_complete(run_dir):
        return
    env = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "glx", "system=dmc", f"system.task={task}",
                           f"method={method}", f"n_iter={n_iter}", "progress=false",
                           f"hydra.run.dir={run_dir}"], env=env, capture_output=True,
                          text=True)
    status = "ok" if proc.returncode == 0 else proc.stderr.strip().splitlines()[-1]
    print(f"{task:28s} {time.perf_counter() - start:6.1f} s  {status}", flush=True)


def row(out: Path, task: str) -> str:
    run_dir = out / task.replace("/", "_")
    if not is_complete(run_dir):
        return f"| `{task}` | - | - | failed or not run | - |"
    run = RunDir(run_dir)
    records = run.records()
    per_iter = statistics.median(r.in_loop_seconds for r in records)
    limits = run.config()["system"]["velocity_limit"]
    last = records[-1].onestep_rmse
    vel = [k for k in last if k.endswith("_dot")]
    rmse = statistics.fmean(last[k] for k in vel)
    box_rms = statistics.fmean(float(limits[k[:-4]]) / math.sqrt(3) for k in vel)
    values = [float(v) for v in limits.values()]
    shown = (", ".join(f"{k} {v:g}" for k, v in limits.items()) if len(values) <= 4
             else f"{len(values)} joints, {min(values):.3g} to {max(values):.3g}")
    return f"| `{task}` | {len(last)} | {shown} | {per_iter:.1f} | {rmse:.3g} / {box_rms:.3g} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-iter", type=int, default=2)
    parser.add_argument("--method", default="iglob")
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/suite_tasks")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/suite_tasks.md")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs" / "usage.md",
                        help="the page whose block 'suite' gets the table")
    parser.add_argument("--note", default="", help="appended to 'one run at a time'")
    args = parser.parse_args()
    names = tasks()
    for task in names:
        run_task(args.out, task, args.method, args.n_iter)
    table = ["| task | GP-state dims | estimated velocity limits | s per iteration | "
             "final one-step velocity RMSE / box RMS |", "|---|---|---|---|---|",
             *(row(args.out, t) for t in names)]
    head = (f"Measured {time.strftime('%Y-%m-%d')} on this 2-core machine with "
            f"`python benchmarks/suite_tasks.py --n-iter {args.n_iter} --method "
            f"{args.method}`: `system=dmc` defaults, one run at a time{args.note}, in-loop "
            "seconds "
            f"per iteration (median over {args.n_iter} iterations), and the final "
            "one-step RMSE of the joint velocities (mean over joints) beside the RMS of "
            "the box's velocity range (limit / √3).")
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text("\n".join(["# dm_control suite tasks", "", head, "", *table, ""]))
    write_block(args.docs, "suite", [head, "", *table])
    print("\n".join(table))


if __name__ == "__main__":
    main()
