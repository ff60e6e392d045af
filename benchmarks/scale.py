"""How far each model goes: fit + one iGlob planning time and peak memory against N.

    python benchmarks/scale.py [--systems reacher3 dmc:cheetah/run] [--sizes 500 1000 ...]

For each system, model (``exact_gp``, ``sgpr``) and size N, one process (so its peak
RSS is its own): random-action rollouts of ``rollout_length`` from x0 up to N
transitions; the model is fitted on N - rollout_length of them (the previous
iteration's fit, as in a run) and then timed refitting on all N, then one iGlob
``propose`` is timed. A size whose process runs past ``--limit`` seconds (10 minutes)
ends that model's column: larger sizes are not tried. Rows are kept in the results
file's JSON, so an interrupted benchmark continues. Writes
``benchmarks/results/scale.md`` (and, with ``--docs docs/performance.md``, that page's
block ``scale``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from glx.study.blocks import write_block

ROOT = Path(__file__).resolve().parents[1]
MODELS = {"exact_gp": [], "sgpr": ["model=sgpr"]}
#: the date of rows saved before rows carried theirs
UNDATED = "2026-12-16"


def system_overrides(system: str) -> list[str]:
    if system.startswith("dmc:"):
        return ["system=dmc", f"system.task={system[4:]}"]
    return [f"system={system}"]


def one(system: str, model: str, n: int) -> dict:
    """One measurement in this process (the ``--one`` mode)."""
    import torch

    import glx
    from glx.build import build
    from glx.runlog import peak_rss_mb
    from glx.threads import thread_limits

    with thread_limits(1):
        cfg = glx.compose([*system_overrides(system), "method=iglob", *MODELS[model]])
        sys_, mdl, method, _ = build(cfg)
        step = int(cfg.rollout_length)
        gen = torch.Generator().manual_seed(7)
        rollouts = -(-n // step)
        acts = sys_.sample_actions(rollouts * step, gen).reshape(rollouts, step, -1)
        states = sys_.rollout(acts)  # rollouts x (step+1) x d_x, each from x0
        f = sys_.features(states)
        fx = f[:, :-1].reshape(-1, f.shape[-1])[:n]
        fn = f[:, 1:].reshape(-1, f.shape[-1])[:n]
        u = acts.reshape(-1, acts.shape[-1])[:n]
        mdl.fit(fx[:n - step], u[:n - step], fn[:n - step])
        t = time.perf_counter()
        report = mdl.fit(fx, u, fn)
        fit_s = time.perf_counter() - t
        t = time.perf_counter()
        method.propose(mdl, sys_, torch.Generator().manual_seed(0))
        plan_s = time.perf_counter() - t
    return {"system": system, "model": model, "n": n, "date": time.strftime("%Y-%m-%d"),
            "fit_s": fit_s, "plan_s": plan_s,
            "total_s": fit_s + plan_s, "fit_iterations": report["iterations"],
            "peak_rss_mb": peak_rss_mb()}


def table(rows: list[dict], system: str, heading: str | None = None) -> list[str]:
    out = [heading or f"## {system}", "",
           "| N | model | fit s | one iGlob planning s | fit + plan s | peak RSS MB | measured |",
           "|---|---|---|---|---|---|---|"]
    for r in sorted((r for r in rows if r["system"] == system), key=lambda r: (r["n"], r["model"])):
        date = r.get("date", UNDATED)
        if "skipped" in r:
            out.append(f"| {r['n']} | {r['model']} | {r['skipped']} | | | | {date} |")
        else:
            out.append(f"| {r['n']} | {r['model']} | {r['fit_s']:.1f} | {r['plan_s']:.1f} | "
                       f"{r['total_s']:.1f} | {r['peak_rss_mb']:.0f} | {date} |")
    return [*out, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["reacher3", "dmc:cheetah/run"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 2000, 5000, 10000])
    parser.add_argument("--models", nargs="+", default=list(MODELS), choices=list(MODELS))
    parser.add_argument("--limit", type=int, default=600, help="seconds a size may take")
    parser.add_argument("--results", type=Path, default=ROOT / "benchmarks/results/scale.md")
    parser.add_argument("--one", nargs=3, metavar=("SYSTEM", "MODEL", "N"))
    parser.add_argument("--docs", type=Path, default=None,
                        help="also write the tables into this page's block 'scale'")
    parser.add_argument("--note", default="",
                        help="the conditions of the measurement, written under the tables")
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], args.one[1], int(args.one[2]))))
        return
    saved = args.results.with_suffix(".json")
    rows = json.loads(saved.read_text()) if saved.is_file() else []
    env = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}
    today = time.strftime("%Y-%m-%d")
    for system in args.systems:
        for model in args.models:
            for n in args.sizes:
                done = [r for r in rows if (r["system"], r["model"], r["n"]) == (system, model, n)]
                if done:
                    if "skipped" in done[0]:
                        break
                    continue
                try:
                    proc = subprocess.run([sys.executable, __file__, "--one", system, model,
                                           str(n)], capture_output=True, text=True, env=env,
                                          timeout=args.limit, check=True)
                    rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
                except subprocess.TimeoutExpired:
                    rows.append({"system": system, "model": model, "n": n, "date": today,
                                 "skipped": f"over {args.limit} s (not finished)"})
                except subprocess.CalledProcessError as err:
                    rows.append({"system": system, "model": model, "n": n, "date": today,
                                 "skipped": "failed: " + (err.stderr.strip().splitlines()
                                                          or [f"exit {err.returncode}"])[-1][:120]})
                saved.write_text(json.dumps(rows, indent=1))
                print(rows[-1], flush=True)
                if "skipped" in rows[-1]:
                    break
    dates = sorted({r.get("date", UNDATED) for r in rows})
    lines = ["# Scale: the exact and the sparse GP against N", "",
             f"Measured {', '.join(dates)} with `python benchmarks/scale.py` "
             "(`--models` and `--sizes` choose the rows; a model's rows end where a size "
             f"ran past `--limit`) on this 2-core machine, one process per row (one "
             "thread): the refit on N points from the fit on N - rollout_length (as in a "
             "run), then one iGlob planning; sgpr with its default `model.n_inducing`.", "",
             *(x for s in args.systems for x in table(rows, s)),
             *([args.note, ""] if args.note else [])]
    args.results.write_text("\n".join(lines))
    if args.docs is not None:
        tables = [x for s in args.systems for x in table(rows, s, heading=f"**{s}**")]
        write_block(args.docs, "scale", tables[:-1])
    print("\n".join(lines))


if __name__ == "__main__":
    main()
