"""Why planned exploration loses to random actions on dm_control reacher/easy.

    python benchmarks/joint_stop.py [--results results] [--seeds 0] [--out DIR]

On the benchmark's reacher/easy every planned method's score is worse than random
actions' (docs/benchmark.md). Two measurements say where and why:

1. From the committed records (``results/reacher_easy/runs*``, no run needed): each
   entry's one-step and long-term area **per output dimension** (the mean over the
   iterations of its RMSE ÷ random's mean final RMSE on that dimension, the board's
   areas before they are averaged over the dimensions).
2. For random, greedy and Sepa on ``--seeds`` (each run about 10 s here; a finished run
   dir is reused): the share of the training states within 0.1 rad of the wrist's joint
   stop, the final GP's length-scales of the two speed outputs on the wrist's sine, and
   the final model's one-step RMSE of the shoulder's speed on 4000 states of the box,
   binned by the wrist's distance from its stop.

Writes ``benchmarks/results/joint_stop.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

from glx.outputs import DATA, MODEL

ROOT = Path(__file__).resolve().parents[1]
TASK = ["system=dmc", "system.task=reacher/easy"]
METHODS = ("random", "greedy", "sepa")
BINS = ((0.0, 1.5), (1.5, 2.5), (2.5, math.pi))  # |wrist angle|, rad


def dimension_areas(results: Path) -> list[str]:
    """Table 1: per entry and family, the mean over seeds of each dimension's area."""
    runs: dict[str, dict[str, list[list[dict]]]] = defaultdict(lambda: defaultdict(list))
    for metrics in sorted(results.glob("reacher_easy/runs*/*_seed*/metrics.jsonl")):
        setting = metrics.parts[-3].removeprefix("runs").removeprefix("_")
        entry = metrics.parts[-2].rsplit("_seed", 1)[0] + (f"+{setting}" if setting else "")
        records = [json.loads(line) for line in metrics.open() if line.strip()]
        for family in ("onestep_rmse", "longterm_rmse"):
            runs[entry][family].append([r[family] for r in records if r["iteration"] >= 1])
    if "random" not in runs:
        return ["(no reacher_easy runs under the results folder)"]
    lines = []
    for family, label in (("onestep_rmse", "one-step"), ("longterm_rmse", "long-term")):
        dims = sorted(runs["random"][family][0][0])
        base = {d: statistics.fmean(run[-1][d] for run in runs["random"][family]) for d in dims}
        lines += [f"{label} area per dimension (mean over seeds; 1 = random's final error):", "",
                  "| entry | seeds | " + " | ".join(dims) + " |",
                  "|---|---|" + "---|" * len(dims)]
        for entry in sorted(runs, key=lambda e: statistics.fmean(
                statistics.fmean(r[i]["shoulder_dot"] for i in range(len(r)))
                for r in runs[e][family])):
            area = {d: statistics.fmean(statistics.fmean(it[d] for it in run) / base[d]
                                        for run in runs[entry][family]) for d in dims}
            lines.append(f"| {entry} | {len(runs[entry][family])} | "
                         + " | ".join(f"{area[d]:.2f}" for d in dims) + " |")
        lines.append("")
    return lines


def run(out: Path, method: str, seed: int) -> Path:
    run_dir = out / f"{method}_seed{seed}"
    if not (run_dir / MODEL).is_file():
        subprocess.run([sys.executable, "-m", "glx", *TASK, f"method={method}", f"seed={seed}",
                        "progress=false", f"hydra.run.dir={run_dir}"], check=True,
                       stdout=subprocess.DEVNULL)
    return run_dir


def stop_rows(out: Path, seeds: list[int]) -> list[str]:
    """Table 2: the wrist stop in the data, the length-scales and the binned errors."""
    import numpy as np
    import torch

    import glx

    lines = ["| method | seed | training states at the stop | length-scale on sin(wrist): "
             "shoulder speed, wrist speed | shoulder-speed RMSE, all | "
             + " | ".join(f"|wrist| {lo:.1f}–{hi:.1f}" for lo, hi in BINS) + " |",
             "|---|---|---|---|---|" + "---|" * len(BINS)]
    for seed in seeds:
        system = None
        for method in METHODS:
            run_dir = run(out, method, seed)
            system_m, model, _ = glx.load_run(run_dir)
            if system is None:  # one evaluation sample per seed, shared by the methods
                system = system_m
                gen = torch.Generator().manual_seed(1000 + seed)
                x, u = system.sample_states(4000, gen), system.sample_actions(4000, gen)
                truth = system.features(system.step(x, u))
                names = list(system.feature_names)
                s, c, v = (names.index(n) for n in ("sin_wrist", "cos_wrist", "shoulder_dot"))
                wrist = torch.atan2(x[:, s], x[:, c]).abs()
                stop = float(system.box_high[1])  # the wrist's range, the box's own bound
            data = np.load(run_dir / DATA)["x"]
            at_stop = float(np.mean(np.abs(np.arctan2(data[:, s], data[:, c])) > stop - 0.1))
            ls = model.lengthscale.detach()
            mean, _ = model.predict(system.features(x), u)
            err = (mean[:, v] - truth[:, v]) ** 2
            binned = [err[(wrist >= lo) & (wrist < hi)] for lo, hi in BINS]
            lines.append(f"| {method} | {seed} | {at_stop:.1%} | {ls[v, s]:.2f}, "
                         f"{ls[names.index('wrist_dot'), s]:.2f} | {err.mean().sqrt():.2f} | "
                         + " | ".join(f"{b.mean().sqrt():.2f}" if len(b) else "–"
                                      for b in binned) + " |")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=ROOT / "results")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--out", type=Path, default=ROOT / "outputs" / "joint_stop")
    a = p.parse_args()
    lines = ["# Planned exploration and the wrist's joint stop on reacher/easy", "",
             f"`python benchmarks/joint_stop.py --seeds {' '.join(map(str, a.seeds))}`", "",
             *dimension_areas(a.results),
             "The wrist stop, the GP's length-scales and where the shoulder's speed is "
             "mispredicted (final model; RMSE in rad/s on 4000 box states):", "",
             *stop_rows(a.out, a.seeds), ""]
    target = ROOT / "benchmarks" / "results" / "joint_stop.md"
    target.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
