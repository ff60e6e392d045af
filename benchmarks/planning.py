"""Which planner settings pay: solvers and restarts on the planning problems of real runs.

    python benchmarks/planning.py [--systems cartpole reacher3] [--seeds 400 401 402]

Runs each (system, method) of ``--methods`` on ``--seeds`` with a planner that, for
every problem a method poses, also solves it with the variants below before
handing the run its usual answer (so the runs themselves are those of the default
planner). Per problem it records:

* **steering** (eqs. 14, 18, a sum of squares): the reach cost and time of
  L-BFGS-B with 8 restarts (glx < 0.2) and of bounded Levenberg-Marquardt from
  1, 2, 4 and 8 starts (zero actions first);
* **entropy problems** (eq. 10/12 point, eq. 11/16/17 trajectories): the final value
  of each of 8 independent L-BFGS-B restarts, so the best of the first ``k`` is
  known for every ``k`` (restarts are independent problems: a test checks it), and
  the value reached from the previous iteration's solution (a warm start).

Writes ``benchmarks/results/planning.md`` (and the raw rows as JSON beside it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import torch

import glx
from glx.planning import LbfgsbPlanner
from glx.planning.base import Objective, PlanResult, SumOfSquares
from glx.run import run
from glx.threads import thread_limits

ROOT = Path(__file__).resolve().parents[1]
LM_STARTS = (1, 2, 4, 8)
#: further LM variants: name -> planner options
LM_VARIANTS = {"lm8_ftol1e-8": {"lm_restarts": 8, "lm_ftol": 1e-8},
               "lm16": {"lm_restarts": 16}, "lm16_ftol1e-8": {"lm_restarts": 16, "lm_ftol": 1e-8},
               # what the iteration budget buys (the default is 100 per start)
               "lm8_maxiter30": {"lm_maxiter": 30}, "lm8_maxiter300": {"lm_maxiter": 300}}
ROWS: list[dict[str, Any]] = []


class ComparingPlanner(LbfgsbPlanner):
    """The default planner, which also solves each problem with the variants."""

    context: dict[str, Any] = {}
    previous: dict[int, torch.Tensor] = {}

    def minimize_squares(self, problem: SumOfSquares, lower, upper, generator,
                         initial=None) -> PlanResult:
        state = generator.get_state()
        row: dict[str, Any] = {"kind": "steer", **self.context}
        for name, planner in [("lbfgsb8", LbfgsbPlanner(least_squares="lbfgsb")),
                              *((f"lm{k}", LbfgsbPlanner(lm_restarts=k)) for k in LM_STARTS),
                              *((n, LbfgsbPlanner(**o)) for n, o in LM_VARIANTS.items())]:
            generator.set_state(state)
            t = time.perf_counter()
            res = planner.minimize_squares(problem, lower, upper, generator, initial)
            row[name] = {"cost": res.fval, "time": time.perf_counter() - t,
                         "iterations": res.iterations.tolist()}
        ROWS.append(row)
        generator.set_state(state)
        self.steering = True  # the run's own steering solve is not an entropy problem
        try:
            return super().minimize_squares(problem, lower, upper, generator, initial)
        finally:
            self.steering = False

    def minimize(self, objective: Objective, lower, upper, generator,
                 initial=None) -> PlanResult:
        res = super().minimize(objective, lower, upper, generator, initial)
        if getattr(self, "steering", False):
            return res
        row = {"kind": "entropy", "n": lower.numel(), **self.context,
               "fvals": res.fvals.tolist(), "time": res.runtime, "schema": 2}
        key = lower.numel()
        if key in self.previous:  # warm start: the previous iteration's solution
            warm = LbfgsbPlanner(restarts=1).minimize(objective, lower, upper,
                                                      torch.Generator(),
                                                      initial=self.previous[key][None])
            row["warm"] = warm.fval
        self.previous[key] = res.x
        ROWS.append(row)
        return res


def run_cells(systems: list[str], methods: list[str], seeds: list[int], out: Path) -> None:
    """Every run (rows of a finished run are read back, so the benchmark resumes)."""
    for system in systems:
        for method in methods:
            for seed in seeds:
                run_dir = out / f"{system}_{method}_seed{seed}"
                saved = run_dir / "planning_rows.json"
                if saved.is_file():
                    ROWS.extend(json.loads(saved.read_text()))
                    continue
                ComparingPlanner.context = {"system": system, "method": method, "seed": seed}
                ComparingPlanner.previous = {}
                cfg = glx.compose([f"system={system}", f"method={method}", f"seed={seed}",
                                   "progress=false", "planner._target_=__main__.ComparingPlanner"])
                first = len(ROWS)
                run(cfg, run_dir)
                saved.write_text(json.dumps(ROWS[first:]))
                print(f"{system} {method} seed {seed}: {len(ROWS)} problems so far", flush=True)


def _med(values: list[float]) -> str:
    return f"{statistics.median(values):.3g}" if values else "-"


def steer_table(rows: list[dict[str, Any]]) -> list[str]:
    names = ["lbfgsb8", *(f"lm{k}" for k in LM_STARTS), *LM_VARIANTS]
    out = ["| system | problems | solver | median s | median iterations (slowest start) | "
           "median cost / L-BFGS-B's | worse than L-BFGS-B by > 1e-6 (share) | "
           "best cost / L-BFGS-B's (worst problem) |",
           "|---|---|---|---|---|---|---|---|"]
    for system in sorted({r["system"] for r in rows}):
        sel = [r for r in rows if r["system"] == system]
        for name in [n for n in names if all(n in r for r in sel)]:
            ratio = [r[name]["cost"] / r["lbfgsb8"]["cost"] for r in sel]
            worse = sum(x > 1 + 1e-6 for x in ratio) / len(ratio)
            slowest = _med([max(r[name]["iterations"]) for r in sel])
            out.append(f"| {system} | {len(sel)} | {name} | {_med([r[name]['time'] for r in sel])} "
                       f"| {slowest} | {_med(ratio)} | {worse:.2f} | {max(ratio):.6g} |")
    return out


def entropy_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The entropy problems' rows. Rows without ``schema`` come from an earlier version
    of this benchmark, which also recorded each run's own L-BFGS-B steering solve as an
    entropy row right after its steering row; those are left out."""
    return [r for i, r in enumerate(rows) if r["kind"] == "entropy"
            and ("schema" in r or not (i and rows[i - 1]["kind"] == "steer"))]


def restart_table(rows: list[dict[str, Any]]) -> list[str]:
    out = ["| system | method | problem size | problems | median s (8 restarts) | best of 1 / 2 "
           "/ 4 restarts: median gap to the best of 8 (relative) | warm start: share at least "
           "as good as the best of 8 |", "|---|---|---|---|---|---|---|"]
    keys = sorted({(r["system"], r["method"], r["n"]) for r in rows})
    for system, method, n in keys:
        sel = [r for r in rows if (r["system"], r["method"], r["n"]) == (system, method, n)]
        gaps = []
        for k in (1, 2, 4):
            gaps.append(_med([(min(r["fvals"][:k]) - min(r["fvals"])) / max(abs(min(r["fvals"])),
                                                                         1e-12) for r in sel]))
        warm = [r["warm"] <= min(r["fvals"]) + 1e-9 * abs(min(r["fvals"])) for r in sel
                if "warm" in r]
        share = f"{sum(warm) / len(warm):.2f} of {len(warm)}" if warm else "-"
        out.append(f"| {system} | {method} | {n} | {len(sel)} | {_med([r['time'] for r in sel])} | "
                   f"{' / '.join(gaps)} | {share} |")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["cartpole", "reacher3"])
    parser.add_argument("--methods", nargs="+", default=["sepa", "info", "glob", "iglob"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[400, 401, 402])
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/planning")
    parser.add_argument("--results", type=Path, default=ROOT / "benchmarks/results/planning.md")
    args = parser.parse_args()
    with thread_limits(1):
        run_cells(args.systems, args.methods, args.seeds, args.out)
    steer = [r for r in ROWS if r["kind"] == "steer"]
    entropy = entropy_rows(ROWS)
    lines = ["# Planner settings that pay", "",
             f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/planning.py "
             f"--systems {' '.join(args.systems)} --methods {' '.join(args.methods)} --seeds "
             f"{' '.join(map(str, args.seeds))}`: every planning problem of those runs, solved "
             "again by each variant in the same process, one thread.", "",
             "## Steering (eqs. 14, 18): L-BFGS-B from 8 starts against bounded "
             "Levenberg-Marquardt from k starts", "", *steer_table(steer), "",
             "## Entropy problems: what the best of k restarts gains", "",
             *restart_table(entropy), ""]
    args.results.write_text("\n".join(lines))
    args.results.with_suffix(".json").write_text(json.dumps(ROWS))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
