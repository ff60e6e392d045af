"""glx's running time beside the paper's Table 2, the planner's inner loop, and scaling.

    python benchmarks/runtime.py [--seeds 100 101 102] [--systems cartpole reacher2 reacher3]
                                 [--out outputs/benchmarks/runtime] [--skip-scale]

Runs every (system, method) cell of Table 2 with the paper's settings, one run at a
time (nothing else should run on the machine), each as its own process
(``python -m glx``), on seeds that no other benchmark uses. A run whose dir already
holds all its iterations is not run again, so an interrupted benchmark continues
where it stopped; the tables are rebuilt from the run dirs each time. Writes
``benchmarks/results/runtime.md``:

* per cell: median (over seeds) in-loop time (the sum of the ``time`` phases in
  ``metrics.jsonl``) and process wall time, the split into fit / plan / execute /
  evaluate, peak RSS, final metrics, and the ratio to the paper's Table 2; Info on
  the reachers runs all its iterations, and its first 4 are set beside the paper's
  4-iteration figure;
* this machine's matmul GFLOP/s and the planner's inner loop at the largest paper
  size (N = 488 training points of the 3-link reacher, 9-dimensional state, a
  61-step entropy rollout for 8 restarts): objective + gradient evaluations per
  second and the FLOP rate they achieve;
* how a fit, one planning problem and peak memory grow with N on the 3-link
  reacher (``--scale-n``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from glx.outputs import PHASES, RunDir, is_complete
from glx.study.paper import TABLE_2  # the paper's Table 2

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MUJOCO_GL", "disable")

INFO_4_ONLY = {"reacher2", "reacher3"}  # the paper's Info figure covers 4 iterations
METHODS = tuple(TABLE_2["cartpole"])  # the methods of Table 2
BEFORE = [
    "Before the speed work (glx at commit d37577a, measured on this machine on "
    "2026-12-13, one run at a time, median of 2 seeds): cart-pole Sepa 27.3 s, Glob "
    "20.6 s, iGlob 23.0 s, Info 26.6 s in-loop; Reacher-v2 iGlob 107 s and Info 142 s "
    "(all 6 iterations), 3-link iGlob 107 s and Info 136 s; a fit took 2-5 s at N = 205 "
    "(`fit_gpytorch_mll`, all outputs one problem) and 27.5 s at N = 427 on Reacher-v2.",
]
BEYOND = [
    "Beyond that size: an exact GP's fit costs O(N^3) per evaluation and its memory "
    "O(N^2) per output and start. Lower `model.fit_starts` (each start is one more "
    "problem in the batch), set `model.fit_maxiter` lower (warm starts converge in a few "
    "dozen iterations), or thin the data; the planner's cost grows only with N^2 per step.",
]


def run_cell(out: Path, system: str, method: str, seed: int) -> Path:
    """One run as its own process, unless its dir already holds every iteration."""
    run_dir = out / f"{system}_{method}_seed{seed}"
    if is_complete(run_dir) and (run_dir / "bench.json").exists():
        return run_dir
    cmd = [sys.executable, "-m", "glx", f"system={system}", f"method={method}",
           f"seed={seed}", "progress=false", f"hydra.run.dir={run_dir}"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
    (run_dir / "bench.json").write_text(json.dumps({"wall_s": wall, "command": cmd}))
    print(f"{system:9s} {method:6s} seed {seed}: {wall:6.1f} s wall", flush=True)
    return run_dir


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def cell_rows(out: Path, seeds: list[int], systems: list[str]) -> list[str]:
    rows = ["| system | method | runs | in-loop s | (first 4 iterations) | wall s | fit s | "
            "plan s | execute s | evaluate s | peak RSS MB | paper s | paper / glx | "
            "target (1/20) | final exploration ratio | final one-step RMSE (mean over dims) |",
            "|" + "---|" * 16]
    for system in systems:
        for method in METHODS:
            dirs = [RunDir(out / f"{system}_{method}_seed{s}") for s in seeds]
            runs = [(d.records(), json.loads((d / "bench.json").read_text())) for d in dirs
                    if d.is_complete() and (d / "bench.json").exists()]
            if not runs:
                continue
            loop = [sum(x.in_loop_seconds for x in r) for r, _ in runs]
            first4 = [sum(x.in_loop_seconds for x in r[:4]) for r, _ in runs]
            phase = {k: _median([sum(x.time[k] for x in r) for r, _ in runs]) for k in PHASES}
            rss = max(x.peak_rss_mb for r, _ in runs for x in r)
            paper = TABLE_2[system][method]
            compared = first4 if (method == "info" and system in INFO_4_ONLY) else loop
            ratio = paper / _median(compared)
            final = [r[-1] for r, _ in runs]
            rmse = _median([statistics.fmean(f.onestep_rmse.values()) for f in final])
            rows.append(
                f"| {system} | {method} | {len(runs)} | {_median(loop):.1f} | "
                f"{_median(first4):.1f} | {_median([b['wall_s'] for _, b in runs]):.1f} | "
                f"{phase['fit']:.1f} | {phase['plan']:.1f} | {phase['execute']:.2f} | "
                f"{phase['evaluate']:.2f} | {rss:.0f} | {paper} | {ratio:.0f}× | "
                f"{paper / 20:.1f} {'✓' if _median(compared) <= paper / 20 else '✗'} | "
                f"{_median([f.exploration_ratio for f in final]):.3g} | {rmse:.3g} |")
    return rows


# --------------------------------------------------------------- inner loop
def matmul_gflops(n: int = 1024, repeats: int = 7) -> float:
    import torch

    a = torch.randn(n, n, dtype=torch.float64)
    b = torch.randn(n, n, dtype=torch.float64)
    a @ b
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times) / 1e9


def inner_loop(n_points: int = 488, horizon: int = 61, restarts: int = 8,
               repeats: int = 9) -> list[str]:
    """Objective + gradient evaluations per second of the largest paper-size problem."""
    import torch

    import glx
    from glx.build import build
    from glx.planning.objectives import reach_cost, reach_residuals, trajectory_entropy

    cfg = glx.compose(["system=reacher3"])
    system, model, method, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(n_points, gen)
    f = system.features(system.rollout(actions))
    model.fit(f[:-1], actions, f[1:])
    f0 = system.features(system.x0).expand(restarts, -1)
    u = system.sample_actions(restarts * horizon, gen).reshape(restarts, horizon, -1)
    weights = method.weights(system, model)
    target = system.features(system.sample_states(1, gen))[0]

    def entropy():
        x = u.clone().requires_grad_(True)
        trajectory_entropy(model, f0, x).sum().backward()

    def reach():
        x = u.clone().requires_grad_(True)
        reach_cost(model, f0, x, target, *weights).sum().backward()

    def residuals():  # one Levenberg-Marquardt step's model evaluation: r and its Jacobian
        reach_residuals(model, f0, u, target, *weights)

    m, n, d = model.d_f, n_points, system.d_f + system.d_u - len(model.ignored_inputs)
    # FLOPs per step and restart: kernel m*N*(2D), mean m*2N, variance m*2N^2 (forward);
    # backward: m*2N^2 (variance) + m*N*(2D) + small; reach cost has no N^2 terms
    flops = {"entropy": horizon * restarts * m * (4 * n * n + 4 * n * d + 4 * n),
             "reach": horizon * restarts * m * (4 * n * d + 4 * n),
             # forward mode: kernel, mean and its input Jacobian (one more N x D matmul)
             "residuals": horizon * restarts * m * (6 * n * d + 4 * n)}
    peak = matmul_gflops()
    lines = [f"- matmul (1024 x 1024, float64, 1 thread): **{peak:.1f} GFLOP/s**"]
    for name, key, fn in (("entropy (eqs. 11, 16, 17)", "entropy", entropy),
                          ("reach cost (eqs. 14, 18)", "reach", reach),
                          ("reach residuals + Jacobian (one LM step)", "residuals", residuals)):
        fn()
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        med = statistics.median(times)
        rate = flops[key] / med / 1e9
        lines.append(f"- {name}, N = {n}, {horizon} steps, {restarts} restarts: "
                     f"{1e3 * med:.1f} ms per evaluation with derivatives, {1 / med:.0f} per "
                     "second, "
                     f"{rate:.1f} GFLOP/s = {100 * rate / peak:.0f} % of matmul")
    return lines


# ------------------------------------------------------------------- scaling
def scaling(sizes: list[int]) -> list[str]:
    """Fit, one planning problem and peak memory against N on the 3-link reacher."""
    import resource

    import torch

    import glx
    from glx.build import build

    cfg = glx.compose(["system=reacher3", "method=iglob"])
    system, model, method, _ = build(cfg)
    gen = torch.Generator().manual_seed(1)
    biggest = max(sizes)
    actions = system.sample_actions(biggest, gen)
    f = system.features(system.rollout(actions))
    rows = ["| N | fit s (warm start from N - 61) | one iGlob iteration's planning s | "
            "fit + plan s | peak RSS MB |", "|---|---|---|---|---|"]
    over = None
    for n in sizes:
        warm = max(n - 61, 20)
        model.fit(f[:warm], actions[:warm], f[1:warm + 1])  # the previous iteration's fit
        t = time.perf_counter()
        model.fit(f[:n], actions[:n], f[1:n + 1])
        fit_s = time.perf_counter() - t
        t = time.perf_counter()
        method.propose(model, system, torch.Generator().manual_seed(0))
        plan_s = time.perf_counter() - t
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        rows.append(f"| {n} | {fit_s:.2f} | {plan_s:.2f} | {fit_s + plan_s:.1f} | {rss:.0f} |")
        print(rows[-1], flush=True)
        if over is None and fit_s + plan_s > 60:
            over = n
        if fit_s + plan_s > 300:  # larger sizes would take the better part of an hour
            rows.append(f"| > {n} | not measured: an iteration at N = {n} already took "
                        f"{fit_s + plan_s:.0f} s | | | |")
            break
    rows.append("")
    rows.append(f"An iteration (fit + planning) first exceeds one minute at N = {over}."
                if over else "No size measured here needs a minute per iteration.")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102])
    parser.add_argument("--systems", nargs="+", default=list(TABLE_2))
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/runtime")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/runtime.md")
    parser.add_argument("--skip-runs", action="store_true")
    parser.add_argument("--skip-scale", action="store_true")
    parser.add_argument("--scale-n", type=int, nargs="+",
                        default=[50, 122, 244, 488, 1000, 1500, 2000])
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    if not args.skip_runs:
        for system in args.systems:
            for method in METHODS:
                for seed in args.seeds:
                    run_cell(args.out, system, method, seed)
    title, inner_title = "# Running time against the paper's Table 2", "## Planner inner loop"
    if not args.skip_runs:
        cells = [f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/runtime.py "
                 f"--seeds {' '.join(map(str, args.seeds))}` (one run at a time; medians over "
                 "seeds; in-loop = sum of the `time` phases in `metrics.jsonl`; Info on the "
                 "reachers is compared over its first 4 iterations, as the paper's figure).",
                 "", *cell_rows(args.out, args.seeds, args.systems), "", *BEFORE]
    elif args.results.exists() and inner_title in args.results.read_text():
        # --skip-runs keeps the cell table of the last full run
        kept = args.results.read_text().split(inner_title, 1)[0].split(title, 1)[-1]
        cells = kept.strip("\n").splitlines()
    else:
        cells = []
    lines = [title, "", *cells, "", inner_title, "", *inner_loop()]
    scale_title = "## Scaling with N (3-link reacher)"
    if not args.skip_scale:
        lines += ["", scale_title, "", *scaling(args.scale_n), "", *BEYOND]
    elif args.results.exists() and scale_title in args.results.read_text():
        # --skip-scale keeps the scaling table of the last full run
        kept = args.results.read_text().split(scale_title, 1)[1].split("\n## ", 1)[0]
        lines += ["", scale_title + kept.rstrip("\n")]
    quality = ROOT / "benchmarks/results/speed_quality.md"
    if quality.exists():  # written by benchmarks/speed_quality.py
        lines += ["", "## Accuracy before and after the speed work", "",
                  *quality.read_text().splitlines()[1:]]
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
