"""What the restarts cost: each run's problems solved again from their winning start alone.

    python benchmarks/speed_floor.py [--methods sepa iglob] [--seeds 201 202 203]
        [--stack-dir outputs/benchmarks/paper_stack/stack_1_limited-memory]

Runs each cart-pole method with the default settings; for every problem the run
poses, once the run has its usual answer, it solves that problem again from the
start that won alone, and times it:

* planning problems (entropy ones by L-BFGS-B, steering by Levenberg-Marquardt): the
  restarts are independent problems (each its own line search, damping and stopping
  test), so the winning start alone reaches the same answer, in its own iterations;
* the exact fit (eq. 3 per output by L-BFGS-B): each output's winning start alone.

The **floor** of a run is its in-loop time with each problem's time replaced by its
winner-alone time: what the run would cost if one knew beforehand which start wins,
an oracle no setting can beat with these solvers and this rollout. A run is not
changed by it (the re-solves use their own generators). Against the paper's stack
(``benchmarks/paper_stack.py``'s run dirs, when present) it says which in-loop ratio
the restarts stand between: a ratio above the floor's cannot be had by cutting
starts, only by cheaper rollouts and fits or solvers needing fewer iterations.
Also the fit from the previous fit alone (``model.fit_warm_above=0``, a setting a
user can choose): its time and how much lower eq. 3 ends.

Writes ``benchmarks/results/speed_floor.md`` (raw rows as JSON beside it).
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import time
from pathlib import Path
from typing import Any

import torch
from paper_stack import OUT as PAPER_STACK_OUT
from paper_stack import stack_dir, stack_phases

import glx
import glx.models.exact_gp as exact_gp
from glx.methods.catalog import method_names
from glx.models import ExactGPModel
from glx.outputs import PHASES
from glx.planning import LbfgsbPlanner
from glx.planning.base import SumOfSquares
from glx.planning.lbfgsb import _starts
from glx.planning.least_squares import solve_bounded
from glx.run import run

ROOT = Path(__file__).resolve().parents[1]
#: per run: the problems' default and winner-alone seconds, by kind
LOG: dict[str, float] = {}


def _add(key: str, seconds: float) -> None:
    LOG[key] = LOG.get(key, 0.0) + seconds


class FloorPlanner(LbfgsbPlanner):
    """The default planner; each problem is solved again from its winning start alone."""

    def minimize(self, objective, lower, upper, generator, initial=None):
        x0 = _starts(self.restarts, lower, upper, _copy(generator), initial)
        res = super().minimize(objective, lower, upper, generator, initial)
        best = int(torch.argmin(torch.nan_to_num(res.fvals, nan=torch.inf)))
        alone = LbfgsbPlanner(restarts=1, maxiter=self.maxiter, ftol=self.ftol, gtol=self.gtol,
                              maxcor=self.maxcor)
        t = time.perf_counter()
        one = alone.minimize(objective, lower, upper, torch.Generator(), initial=x0[best:best + 1])
        _add("plan_alone", time.perf_counter() - t)
        _add("plan_default", res.runtime)
        _compare("plan", one.fval, res.fval, int(one.iterations[0]), int(res.iterations[best]))
        return res

    def minimize_squares(self, problem: SumOfSquares, lower, upper, generator, initial=None):
        if self.least_squares == "lbfgsb":
            return super().minimize_squares(problem, lower, upper, generator, initial)
        x0 = _starts(self.lm_restarts, lower, upper, _copy(generator), initial)
        res = super().minimize_squares(problem, lower, upper, generator, initial)
        best = int(torch.argmin(res.fvals))
        t = time.perf_counter()
        with torch.no_grad():
            one = solve_bounded(problem.residuals, x0[best:best + 1], lower, upper,
                                maxiter=self.lm_maxiter, ftol=self.lm_ftol)
        _add("steer_alone", time.perf_counter() - t)
        _add("steer_default", res.runtime)
        _compare("steer", float(one.cost[0]), res.fval, int(one.iterations[0]),
                 int(res.iterations[best]))
        return res


def _compare(kind: str, alone: float, default: float, alone_its: int, default_its: int) -> None:
    """Count the problems whose winner-alone solve did not retrace the default's winner.

    Mathematically the same path; in floating point a batch of 8 and a batch of 1 can
    round differently (batched matmuls block differently), and a long nonconvex
    solve can then part ways: counted, with the largest relative difference in the
    value reached and the iterations of both.
    """
    _add(f"{kind}_problems", 1.0)
    gap = abs(alone - default) / (1 + abs(default))
    if gap > 1e-9 or alone_its != default_its:
        _add(f"{kind}_parted", 1.0)
        LOG[f"{kind}_worst_gap"] = max(LOG.get(f"{kind}_worst_gap", 0.0), gap)
    _add(f"{kind}_iterations_default", default_its)
    _add(f"{kind}_iterations_alone", alone_its)


def _copy(generator: torch.Generator) -> torch.Generator:
    twin = torch.Generator()
    twin.set_state(generator.get_state())
    return twin


_maximise_mll = exact_gp.maximise_mll


def _timed_maximise_mll(z, y, starts, bounds, **kw):
    """The fit's L-BFGS-B (timed), then each output's winning start alone (timed)."""
    t = time.perf_counter()
    res = _maximise_mll(z, y, starts, bounds, **kw)
    _add("fit_solve_default", time.perf_counter() - t)
    winners = starts[torch.arange(len(starts)), torch.tensor(res.best_start)][:, None]
    t = time.perf_counter()
    one = _maximise_mll(z, y, winners, bounds, **kw)
    _add("fit_solve_alone", time.perf_counter() - t)
    _add("fit_problems", 1.0)
    _add("fit_parted", float((one.mll - res.mll).abs().max() > 1e-6 * res.mll.abs().max()))
    return res


class FloorModel(ExactGPModel):
    """The default exact GP; each refit is also timed from the previous fit alone."""

    def fit(self, f, u, f_next):
        start = time.perf_counter()
        twin = copy.copy(self)  # a fit rebinds the attributes it sets: the run's model stays
        twin.fit_warm_above = 0
        exact_gp.maximise_mll = _maximise_mll  # the twin's solve: neither timed nor re-solved
        try:
            t = time.perf_counter()
            warm = ExactGPModel.fit(twin, f, u, f_next)
            _add("fit_warm", time.perf_counter() - t)
        finally:
            exact_gp.maximise_mll = _timed_maximise_mll
        _add("fit_extra", time.perf_counter() - start)
        report = super().fit(f, u, f_next)
        _add("fit_warm_mll_gap", report["mll"] - warm["mll"])
        return report


def one_run(method: str, seed: int, out: Path) -> dict[str, Any]:
    run_dir = out / f"{method}_seed{seed}"
    saved = run_dir / "floor.json"
    if saved.is_file():
        return json.loads(saved.read_text())
    LOG.clear()
    cfg = glx.compose([f"method={method}", f"seed={seed}", "progress=false",
                       "planner._target_=__main__.FloorPlanner",
                       "model._target_=__main__.FloorModel"])
    records = run(cfg, run_dir)
    row = {"method": method, "seed": seed, **LOG,
           **{p: sum(float(r.time.get(p, 0.0)) for r in records) for p in PHASES}}
    # the run's own seconds: the re-solves ran inside its timed fit and plan phases
    row["fit"] -= row["fit_solve_alone"] + row["fit_extra"]
    row["plan"] -= row["plan_alone"] + row.get("steer_alone", 0.0)
    row["in_loop"] = row["fit"] + row["plan"] + row["execute"] + row["evaluate"]
    # the floor: each problem's default seconds replaced by its winner-alone seconds
    row["floor"] = (row["in_loop"] - row["plan_default"] - row.get("steer_default", 0.0)
                    - row["fit_solve_default"] + row["plan_alone"]
                    + row.get("steer_alone", 0.0) + row["fit_solve_alone"])
    if row.get("steer_problems"):
        row.update(rollout_times(run_dir))
    row["measured"] = time.strftime("%Y-%m-%d")  # the results file is dated by its runs
    saved.write_text(json.dumps(row))
    return row


def rollout_times(run_dir: Path) -> dict[str, float]:
    """ms of one steering residual evaluation (the M-step mean rollout with its Jacobian,
    ``DynamicsModel.mean_rollout_jacobian``) on the run's last model, from 1 and 8 starts
    (median of 7 repeats of 20 calls), and its torch operations per step (torch.profiler)."""
    system, model, cfg = glx.load_run(run_dir)
    gen = torch.Generator().manual_seed(0)
    out = {}
    for b in (1, 8):
        f0 = system.features(system.x0)[None].expand(b, -1)
        u = system.u_min + (system.u_max - system.u_min) * torch.rand(
            b, int(cfg.method.M), len(system.u_min), generator=gen, dtype=torch.float64)
        times = []
        for _ in range(7):
            t = time.perf_counter()
            for _ in range(20):
                model.mean_rollout_jacobian(f0, u)
            times.append((time.perf_counter() - t) / 20)
        out[f"rollout_ms_{b}"] = 1e3 * statistics.median(times)
    out["M"] = int(cfg.method.M)
    with torch.profiler.profile() as prof:  # torch ops per step (views included)
        model.mean_rollout_jacobian(f0, u)
    top = [e for e in prof.events() if e.cpu_parent is None]
    out["ops_per_step"] = len(top) / int(cfg.method.M)
    return out


def _ratio(values: list[float]) -> str:
    return f"{statistics.median(values):.1f}× ({min(values):.1f}-{max(values):.1f})"


def stack_in_loop(run_dir: Path, method: str, seed: int) -> float | None:
    """The stack's in-loop seconds on (method, seed), where paper_stack.py left a run."""
    path = run_dir / f"{method}_s{seed}.json"
    return stack_phases(path)["in_loop"] if path.is_file() else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--methods", nargs="+", default=["sepa", "iglob"],
                        choices=[m for m in method_names() if m != "random"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[201, 202, 203])
    parser.add_argument("--stack-dir", type=Path,
                        default=stack_dir(PAPER_STACK_OUT, "1", "limited-memory"))
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/speed_floor")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/speed_floor.md")
    args = parser.parse_args()
    torch.set_num_threads(1)
    exact_gp.maximise_mll = _timed_maximise_mll  # the fit's solver, timed and re-solved
    rows = []
    for method in args.methods:
        for seed in args.seeds:
            row = one_run(method, seed, args.out)
            row["stack"] = stack_in_loop(args.stack_dir, method, seed)
            rows.append(row)
            print(method, seed, {k: round(v, 3) for k, v in row.items()
                                 if isinstance(v, float)}, flush=True)
    med = statistics.median
    defaults = glx.compose()
    starts = (f"planning: {defaults.planner.restarts} L-BFGS-B and "
              f"{defaults.planner.lm_restarts} Levenberg-Marquardt starts; the fit: "
              f"{defaults.model.fit_starts} per output")

    def cell(rs: list[dict], key: str) -> str:
        values = [r[key] for r in rs if r.get(key) is not None]
        return f"{med(values):.2f}" if values else "-"

    lines = ["# What the restarts cost (cart-pole)", "",
             f"Measured {', '.join(sorted({r['measured'] for r in rows}))}, one thread: `python "
             f"benchmarks/speed_floor.py --methods {' '.join(args.methods)} --seeds "
             f"{' '.join(map(str, args.seeds))}`. Each run with the default settings; every "
             f"problem it posed solved again from its winning start alone ({starts}). "
             "**Floor** = the run's in-loop "
             "seconds with each problem's time replaced by its winner-alone time: an "
             "oracle (it knows which start wins) that no choice of starts can beat with "
             "these solvers; floor / in-loop comes from one process, so this machine's drift "
             "from hour to hour cancels in it. Stack = the paper's kind of stack on the "
             "same seeds, from `benchmarks/paper_stack.py`'s run dirs (one BLAS thread), "
             "where they were found: not run beside these runs. "
             "Medians over seeds, seconds; ratios per seed, median (range).", "",
             "| method | in-loop | fit (its L-BFGS-B) | fit's winning starts alone | plan "
             "problems | winning starts alone | floor | floor / in-loop | stack | "
             "stack / in-loop | stack / floor |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for method in args.methods:
        rs = [r for r in rows if r["method"] == method]
        for r in rs:
            r["plan_all"] = r["plan_default"] + r.get("steer_default", 0.0)
            r["plan_all_alone"] = r["plan_alone"] + r.get("steer_alone", 0.0)
        ratios = [(r["stack"] / r["in_loop"], r["stack"] / r["floor"]) for r in rs if r["stack"]]
        lines.append(
            f"| {method} | {cell(rs, 'in_loop')} | {cell(rs, 'fit')} "
            f"({cell(rs, 'fit_solve_default')}) | {cell(rs, 'fit_solve_alone')} | "
            f"{cell(rs, 'plan_all')} | {cell(rs, 'plan_all_alone')} | {cell(rs, 'floor')} | "
            f"{statistics.median(r['floor'] / r['in_loop'] for r in rs):.2f} | "
            f"{cell(rs, 'stack')} | "
            + (f"{_ratio([a for a, _ in ratios])} | {_ratio([b for _, b in ratios])} |"
               if ratios else "- | - |"))
    by = {m: [r for r in rows if r["method"] == m] for m in args.methods}
    steering = [m for m in args.methods if any("steer_default" in r for r in by[m])]
    lines += ["", "Of which steering (eqs. 14, 18; Levenberg-Marquardt): " + "; ".join(
        f"{m} {cell(by[m], 'steer_default')} s with {defaults.planner.lm_restarts} starts, "
        f"{cell(by[m], 'steer_alone')} s "
        "from the winner alone" for m in steering) + ". One steering residual evaluation "
        "(the mean rollout of M steps with its Jacobian in the actions) on each run's last "
        "model: " + "; ".join(
            f"{m} (M = {by[m][0]['M']}) {cell(by[m], 'rollout_ms_1')} ms from one start, "
            f"{cell(by[m], 'rollout_ms_8')} ms from 8, "
            f"{med(r['ops_per_step'] for r in by[m]):.0f} torch operations a step (views "
            "included)" for m in steering) + ".", "",
              "The fit from the previous fit alone (`model.fit_warm_above=0`), on the same "
              "data: " + "; ".join(
                  f"{m} {cell(by[m], 'fit_warm')} s, eq. 3 (summed over the run's fits) lower by "
                  f"{cell(by[m], 'fit_warm_mll_gap')} nats in the median run, "
                  f"{max(r['fit_warm_mll_gap'] for r in by[m]):.1f} in the worst"
                  for m in args.methods) + ".", "",
              "Winner-alone solves that did not retrace the default's winner (a batch of "
              "one rounds differently from a batch of eight, and a long nonconvex solve can "
              "then part ways; the floor takes the alone solve's time either way): " + "; ".join(
                  f"{kind} {sum(r.get(f'{kind}_parted', 0.0) for r in rows):.0f} of "
                  f"{sum(r.get(f'{kind}_problems', 0.0) for r in rows):.0f} problems (largest "
                  f"relative difference in the value reached "
                  f"{max(r.get(f'{kind}_worst_gap', 0.0) for r in rows):.2g}; iterations "
                  f"{sum(r.get(f'{kind}_iterations_alone', 0.0) for r in rows):.0f} alone "
                  f"against {sum(r.get(f'{kind}_iterations_default', 0.0) for r in rows):.0f})"
                  for kind in ("plan", "steer")) + "; fits (eq. 3 off by more than 1e-6 relative) "
              f"{sum(r.get('fit_parted', 0.0) for r in rows):.0f} of "
              f"{sum(r.get('fit_problems', 0.0) for r in rows):.0f}.", ""]
    args.results.write_text("\n".join(lines))
    args.results.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
