"""Did the speed work cost accuracy? Cart-pole runs before/after, and fits on the same data.

    git worktree add BEFORE d37577a      # glx before the speed work
    python benchmarks/speed_quality.py --before BEFORE [--seeds 200 201 202 203 204]

1. Runs every method of Table 2 on the cart-pole over ``--seeds`` with the code of
   ``--before`` and with this checkout (two jobs at a time: accuracy, not time, is
   measured), and compares the final one-step and long-term RMSE per dimension
   (mean ± std over seeds, and the per-seed paired difference).
2. On each "before" run's own ``data.npz`` (205 transitions), fits the GP with
   botorch's ``fit_gpytorch_mll`` (glx's fit before, ``model.fitter=botorch``) and
   with glx's batched per-output fit, and compares eq. 3 and the one-step RMSE.

Run dirs under ``--out`` are reused, so an interrupted comparison continues.
Writes ``benchmarks/results/speed_quality.md``. With ``--after-runs DIR`` the
"after" runs are taken from ``DIR/<method>_seed<k>`` (e.g. the study's
``results/cartpole/runs``) instead of being run, and ``--methods`` picks the methods;
the paired differences then carry a two-sided Wilcoxon signed-rank p per dimension.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from runtime import TABLE_2  # the paper's Table 2 (benchmarks/runtime.py)

from glx.outputs import DATA, RunDir, is_complete

ROOT = Path(__file__).resolve().parents[1]
METHODS = tuple(TABLE_2["cartpole"])  # every method of Table 2
os.environ.setdefault("MUJOCO_GL", "disable")


def _finals(run_dir: Path, family: str) -> dict[str, float]:
    """The final record's ``family`` values of a complete run."""
    return getattr(RunDir(run_dir).records()[-1], family)


def _run(repo: Path, run_dir: Path, method: str, seed: int) -> Path:
    if is_complete(run_dir):
        return run_dir
    env = {**os.environ, "PYTHONPATH": str(repo), "MUJOCO_GL": "disable"}
    cmd = [sys.executable, "-m", "glx", f"method={method}", f"seed={seed}", "progress=false",
           f"hydra.run.dir={run_dir}"]
    proc = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd} in {repo} failed:\n{proc.stderr[-2000:]}")
    print(f"{repo.name}: {method} seed {seed} done", flush=True)
    return run_dir


def _mean_std(values: list[float]) -> str:
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.3g} ± {sd:.2g}"


def run_comparison(before: Path, out: Path, seeds: list[int],
                   methods: tuple[str, ...] = METHODS, after_runs: Path | None = None
                   ) -> list[str]:
    from scipy.stats import wilcoxon

    dirs = {"before": out / "before", "after": after_runs or out / "after"}
    jobs = [(repo, dirs[tag] / f"{m}_seed{s}", m, s) for tag, repo in
            (("before", before), ("after", ROOT)) for m in methods for s in seeds
            if tag == "before" or after_runs is None]
    with ThreadPoolExecutor(1 if after_runs else 2) as pool:
        list(pool.map(lambda j: _run(*j), jobs))
    lines = []
    for family in ("onestep_rmse", "longterm_rmse"):
        dims = list(_finals(dirs["after"] / f"{methods[0]}_seed{seeds[0]}", family))
        lines += [f"### final {family.replace('_', ' ')} (iteration 4, 205 samples), "
                  f"mean ± std over {len(seeds)} seeds", "",
                  "| method | code | " + " | ".join(dims) + " |",
                  "|---|---|" + "---|" * len(dims)]
        for m in methods:
            finals = {tag: [_finals(dirs[tag] / f"{m}_seed{s}", family) for s in seeds]
                      for tag in ("before", "after")}
            for tag in ("before", "after"):
                cells = [_mean_std([f[d] for f in finals[tag]]) for d in dims]
                lines.append(f"| {m} | {tag} | " + " | ".join(cells) + " |")
            pairs = {d: [a[d] - b[d] for a, b in zip(finals["after"], finals["before"],
                                                      strict=True)] for d in dims}
            lines.append(f"| {m} | after − before (paired) | "
                         + " | ".join(_mean_std(pairs[d]) for d in dims) + " |")
            if len(seeds) >= 6:
                lines.append(f"| {m} | Wilcoxon p (two-sided) | " + " | ".join(
                    f"{wilcoxon(pairs[d]).pvalue:.2g}" for d in dims) + " |")
        lines.append("")
    return lines


def fit_comparison(out: Path, seeds: list[int]) -> list[str]:
    import time

    import torch

    import glx
    from glx.build import build
    from glx.data import Transitions

    torch.set_num_threads(1)
    lines = ["| data (before run) | botorch eq. 3 | batched eq. 3 | relative gain | "
             "botorch s | batched s | one-step RMSE botorch (mean over dims) | batched |",
             "|---|---|---|---|---|---|---|---|"]
    worse = 0
    for m in METHODS:
        for s in seeds:
            data = Transitions.load(out / "before" / f"{m}_seed{s}" / DATA)
            row = {}
            for fitter in ("botorch", "batched"):
                system, model, _, ev = build(glx.compose([f"model.fitter={fitter}"]))
                t = time.perf_counter()
                report = model.fit(system.features(data.x), data.u,
                                   system.features(data.x_next))
                row[fitter] = (report["mll"], time.perf_counter() - t,
                               statistics.fmean(ev.onestep(model)[0].values()))
            (mb, tb, rb), (mg, tg, rg) = row["botorch"], row["batched"]
            gain = (mg - mb) / abs(mb)
            worse += gain < -1e-4
            lines.append(f"| {m} seed {s} | {mb:.2f} | {mg:.2f} | {gain:+.2e} | {tb:.2f} | "
                         f"{tg:.2f} | {rb:.4g} | {rg:.4g} |")
    lines += ["", f"Fits whose eq. 3 is below botorch's by more than 1e-4 relative: {worse}."]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True,
                        help="a checkout of glx before the speed work")
    parser.add_argument("--seeds", type=int, nargs="+", default=[200, 201, 202, 203, 204])
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/speed_quality")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/speed_quality.md")
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--after-runs", type=Path, default=None,
                        help="take the 'after' runs from DIR/<method>_seed<k>")
    parser.add_argument("--skip-fits", action="store_true")
    args = parser.parse_args()
    command = " ".join(["python benchmarks/speed_quality.py", *sys.argv[1:]])
    lines = ["# Accuracy before and after the speed work (cart-pole)", "",
             f"`{command}`", "", "## Whole runs", "",
             *run_comparison(args.before.resolve(), args.out, args.seeds,
                             tuple(args.methods), args.after_runs)]
    if not args.skip_fits:
        lines += ["", "## The same data, two fits", "", *fit_comparison(args.out, args.seeds)]
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
