"""Steering solvers on the same problems: multiple shooting, single-shooting LM and IPOPT.

    python benchmarks/steering.py RUN_DIR [RUN_DIR ...] [--budgets 10 20 50 100]
        [--results benchmarks/results/steering.md]

Needs ``casadi`` beside glx (``pip install casadi``; not a glx dependency). For each run
dir of a steering method (Sepa, Glob, iGlob: its last fitted model and its records'
targets), every steering problem of eqs. 14/18 — from x0 to each recorded target over
the method's ``M`` steps, with glx's weights — is solved from the same 8 starts (zero
actions, then uniform random ones; the states their mean rollout) by

* glx's multiple shooting (``planner.least_squares=ms``) with each ``--budgets``
  iteration count;
* glx's single-shooting Levenberg-Marquardt (``planner.least_squares=lm``) likewise;
* IPOPT (CasADi 3, limited-memory Hessian as the paper's kind of stack runs it, and the
  exact Hessian) on the multiple-shooting NLP over the same GP mean (glx's fitted
  predictor written as a CasADi expression), to its own tolerance (1e-6, 500 iterations).

Each solution is scored by the single-shooting reach cost of its best start's actions
(what glx executes). Per solver: the median over problems of that cost divided by the
best any solver found, the share of problems within 1 % of it, the median iterations of
the winning start and the median wall seconds per problem (glx: all starts together;
IPOPT: the starts one after another). Writes the results file (raw rows as JSON beside).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

import glx
from glx.models.exact_gp import ExactGPModel
from glx.outputs import RunDir
from glx.planning.base import Steering
from glx.planning.least_squares import solve_bounded
from glx.planning.objectives import reach_cost, reach_residuals
from glx.planning.shooting import solve_shooting
from glx.threads import thread_limits
from glx.types import DTYPE

ROOT = Path(__file__).resolve().parents[1]


def casadi_mean(model: ExactGPModel):
    """The fitted GP's next-state mean as a CasADi function of ``(f d_f, u d_u)``: eqs. 5
    with the predictor's own factors (scaled inputs, centre, alpha with the output scale),
    plus ``f`` on outputs predicted as differences."""
    import casadi as ca

    pred = model.predictor
    d_f = model.d_f
    xs, center = pred.x_scaled.numpy(), pred.center[:, 0].numpy()
    weight, alpha = pred.weight.numpy(), pred.alpha.numpy()
    sf2 = pred.outputscale.numpy()
    delta = model.targets.weights
    z = ca.SX.sym("z", xs.shape[-1])
    outs = []
    for j in range(len(sf2)):
        zs = z * ca.DM(weight[j]) - ca.DM(center[j])
        diff = ca.DM(xs[j]) - ca.repmat(zs.T, xs.shape[1], 1)
        k = sf2[j] * ca.exp(-0.5 * ca.sum2(diff**2))
        mean = ca.dot(ca.DM(alpha[j]), k)
        if delta is not None and float(delta[j]):
            mean = mean + z[j]
        outs.append(mean)
    return ca.Function("mu", [z], [ca.vertcat(*outs)]), d_f


def ipopt_steer(model: ExactGPModel, problem: Steering, starts: torch.Tensor,
                lower: torch.Tensor, upper: torch.Tensor, hessian: str) -> dict:
    """IPOPT on the multiple-shooting NLP from each start; the best start's actions."""
    import casadi as ca

    mu, d_f = casadi_mean(model)
    horizon, d_u = problem.horizon, len(problem.r)
    w = ca.SX.sym("w", d_f * horizon + d_u * horizon)
    xs = ca.reshape(w[:d_f * horizon], d_f, horizon)
    us = ca.reshape(w[d_f * horizon:], d_u, horizon)
    prev = ca.horzcat(ca.DM(problem.f0.numpy()), xs[:, :horizon - 1])
    step = mu.map(horizon)
    defects = ca.vec(xs - step(ca.vertcat(prev, us)))
    target = ca.DM(problem.target.numpy())
    q, r, q_t = (ca.DM(v.numpy()) for v in (problem.q, problem.r, problem.q_t))
    err = prev - ca.repmat(target, 1, horizon)
    cost = (ca.sum2(ca.sum1((err**2) * ca.repmat(q, 1, horizon)))
            + ca.sum2(ca.sum1((us**2) * ca.repmat(r, 1, horizon)))
            + ca.sum1(((xs[:, -1] - target) ** 2) * q_t))
    solver = ca.nlpsol("steer", "ipopt", {"x": w, "f": cost, "g": defects},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                        "ipopt.max_iter": 500, "ipopt.tol": 1e-6,
                        "ipopt.hessian_approximation": hessian})
    lbw = [-ca.inf] * (d_f * horizon) + lower.tolist()
    ubw = [ca.inf] * (d_f * horizon) + upper.tolist()
    runs = []
    for start in starts:
        states = problem.rollout(start.reshape(1, horizon, d_u))[0, 1:]
        w0 = torch.cat([states.T.reshape(-1), start.reshape(horizon, d_u).T.reshape(-1)])
        t = time.perf_counter()
        sol = solver(x0=w0.numpy(), lbx=lbw, ubx=ubw, lbg=0, ubg=0)
        seconds = time.perf_counter() - t
        u = torch.tensor(sol["x"].full()[d_f * horizon:, 0], dtype=DTYPE)
        runs.append({"u": u.reshape(d_u, horizon).T.reshape(-1), "seconds": seconds,
                     "iterations": int(solver.stats()["iter_count"])})
    return runs


def problems(run_dir: Path):
    """The run's last model and a Steering problem per recorded target."""
    from hydra.utils import instantiate

    system, model, cfg = glx.load_run(run_dir)
    method = instantiate(cfg.method)
    q, r, q_t = method.weights(system, model)
    f0 = system.features(system.x0)

    def rollout(actions):
        with torch.no_grad():
            return model.mean_rollout(f0.expand(len(actions), -1), actions, variance=False)[0]

    for record in RunDir(run_dir).records():
        target = (record.plan or {}).get("target")
        if target is None:
            continue
        x = system.from_box(torch.tensor([target[n] for n in system.box_names], dtype=DTYPE))
        yield system, model, Steering(f0, system.features(x), q, r, q_t, method.M,
                                      model.mean_jacobian, rollout)


def solve_all(run_dir: Path, budgets: list[int]) -> list[dict]:
    rows = []
    for system, model, problem in problems(run_dir):
        horizon = problem.horizon
        lower, upper = system.u_min.repeat(horizon), system.u_max.repeat(horizon)
        gen = torch.Generator().manual_seed(0)
        starts = lower + (upper - lower) * torch.rand(8, lower.numel(), generator=gen,
                                                      dtype=DTYPE)
        starts[0] = 0.0

        def cost(u, problem=problem, model=model, horizon=horizon):
            with torch.no_grad():
                return reach_cost(model, problem.f0.expand(len(u), -1),
                                  u.reshape(len(u), horizon, -1), problem.target, problem.q,
                                  problem.r, problem.q_t)

        def residuals(z, problem=problem, model=model, horizon=horizon):
            return reach_residuals(model, problem.f0.expand(len(z), -1),
                                   z.reshape(len(z), horizon, -1), problem.target, problem.q,
                                   problem.r, problem.q_t)

        row = {"run": run_dir.name, "M": horizon}
        for k in budgets:
            with torch.no_grad():
                t = time.perf_counter()
                ms = solve_shooting(problem, starts, lower, upper, maxiter=k)
                row[f"ms{k}"] = _scored(cost(ms.x), ms.iterations, time.perf_counter() - t)
                t = time.perf_counter()
                lm = solve_bounded(residuals, starts, lower, upper, maxiter=k)
                row[f"lm{k}"] = _scored(cost(lm.x), lm.iterations, time.perf_counter() - t)
        for hessian in ("limited-memory", "exact"):
            runs = ipopt_steer(model, problem, starts, lower, upper, hessian)
            c = cost(torch.stack([r["u"] for r in runs]))
            row[f"ipopt_{hessian}"] = _scored(c, torch.tensor([r["iterations"] for r in runs]),
                                              sum(r["seconds"] for r in runs))
        rows.append(row)
        print(run_dir.name, {k: round(v["cost"], 2) for k, v in row.items()
                             if isinstance(v, dict)}, flush=True)
    return rows


def _scored(costs: torch.Tensor, iterations: torch.Tensor, seconds: float) -> dict:
    best = int(torch.nan_to_num(costs, nan=float("inf")).argmin())
    return {"cost": float(costs[best]), "iterations": int(iterations[best]),
            "seconds": seconds}


def table(rows: list[dict]) -> list[str]:
    solvers = [k for k in rows[0] if isinstance(rows[0][k], dict)]
    out = ["| solver | cost / best (median) | within 1 % of the best | iterations of the "
           "winning start (median) | s per problem (median) |", "|---|---|---|---|---|"]
    for s in solvers:
        ratio = [r[s]["cost"] / min(r[k]["cost"] for k in solvers) for r in rows]
        out.append(f"| {s} | {statistics.median(ratio):.3f} | "
                   f"{100 * sum(x <= 1.01 for x in ratio) / len(ratio):.0f} % | "
                   f"{statistics.median(r[s]['iterations'] for r in rows):.0f} | "
                   f"{statistics.median(r[s]['seconds'] for r in rows):.3f} |")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--budgets", type=int, nargs="+", default=[10, 20, 50, 100])
    parser.add_argument("--results", type=Path, default=ROOT / "benchmarks/results/steering.md")
    args = parser.parse_args()
    rows = []
    with thread_limits(1):
        for run_dir in args.runs:
            rows += solve_all(run_dir, args.budgets)
    args.results.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    text = ["# Steering solvers on the same problems", "",
            f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/steering.py "
            f"{' '.join(str(p) for p in args.runs)} --budgets "
            f"{' '.join(map(str, args.budgets))}` (one thread; {len(rows)} problems): every "
            "eq. 14/18 problem of the runs, solved from the same 8 starts by each solver; "
            "scored by the single-shooting reach cost of the winning start's actions.", "",
            *table(rows), ""]
    args.results.write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
