"""Choosing the new methods' defaults on seeds of our own (never the study's 0-19).

    python benchmarks/method_design.py [--systems cartpole reacher2 reacher3] [--seeds 500-505]

Runs every variant of ``VARIANTS`` (the new methods with their candidate settings,
the paper's methods and random as the baseline) on each system over ``--seeds``,
two jobs at a time, resumable (finished runs are skipped), and writes
``benchmarks/results/method_design.md``: per system and variant the one-step and
long-term scores (final RMSE / random's mean final RMSE, averaged over dimensions,
as in the study) and, for each new variant, the seeds on which it beats the best of
the paper's four methods on each score.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from hydra.utils import instantiate

import glx
from glx.outputs import RunDir, is_complete
from glx.study.runs import ABLATIONS, PAPER, SETTINGS
from glx.study.stats import ERROR_COLUMNS, cell, error_ratios, random_baseline

ROOT = Path(__file__).resolve().parents[1]
#: name -> overrides; horizons follow from each system's rollout length; each
#: objective spelled out, so that a variant stays what it was when a default changes
VARIANTS = {
    "random": ["method=random"],
    **{m: [f"method={m}"] for m in PAPER},
    "reach": ["method=reach", "method.objective=entropy_sum"],
    "reach_logdet": ["method=reach", "method.objective=logdet"],
    "info_logdet": ["method=info", "method.objective=logdet"],
    "mi": ["method=mi"],
    "mi_reach": [],  # mi on the last T = 10 of M + T steps (reach's form): see overrides
}


def _mi_reach(system: str) -> list[str]:
    """MI scored on the last T steps after M steering-free steps: reach's horizons."""
    reach = instantiate(glx.compose([f"system={system}", "method=reach"]).method)
    return ["method=mi", f"method.M={reach.M}", f"method.T={reach.T}"]


def overrides(name: str, system: str) -> list[str]:
    """A variant's overrides; a suffix ``+<ablation>`` (``reach+delta``) adds the
    ablation's model setting."""
    base, _, ablation = name.partition("+")
    out = _mi_reach(system) if base == "mi_reach" else VARIANTS[base]
    return [*out, SETTINGS[ablation]] if ablation else out


def run_variant(out: Path, system: str, name: str, seeds: list[int]) -> None:
    todo = [s for s in seeds if not is_complete(out / system / f"{name}_seed{s}")]
    if not todo:
        return
    cmd = [sys.executable, "-m", "glx", "-m", f"system={system}", *overrides(name, system),
           f"seed={','.join(map(str, todo))}", "resume=auto", "progress=false",
           f"hydra.sweep.dir={out / system}", f"hydra.sweep.subdir={name}_seed${{seed}}",
           "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
    env = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    print(f"{system} {name} seeds {todo}: exit {proc.returncode}", flush=True)


def finals(out: Path, system: str, name: str, seeds: list[int], family: str
           ) -> dict[int, dict[str, float]]:
    """``{seed: final record's family}`` of a variant's complete runs."""
    runs = {s: RunDir(out / system / f"{name}_seed{s}").complete_records() for s in seeds}
    return {s: getattr(r[-1], family) for s, r in runs.items() if r is not None}


def variant_scores(out: Path, system: str, seeds: list[int], family: str,
                   names: list[str]) -> dict[str, dict[int, float]]:
    """``{variant: {seed: score}}`` against the default model's random runs, for every
    variant."""
    rnd = finals(out, system, "random", seeds, family)
    if not rnd:
        return {}
    base = random_baseline(rnd)
    return {name: error_ratios(finals(out, system, name, seeds, family), base) for name in names}


def section(out: Path, system: str, seeds: list[int], names: list[str]) -> list[str]:
    one = variant_scores(out, system, seeds, "onestep_rmse", names)
    long = variant_scores(out, system, seeds, "longterm_rmse", names)
    if not one:
        return [f"## {system}: no complete random runs yet", ""]
    rows = [f"## {system}", "", f"| variant | seeds | {ERROR_COLUMNS} | beats "
            "the best of the paper's four on seeds (one-step / long-term) |",
            "|---|---|---|---|---|"]
    for name in names:
        o, lt = one[name], long[name]
        if not o:
            continue
        beat = "-"
        if name not in (*PAPER, "random") and all(one.get(p) for p in PAPER):
            common = [s for s in o if all(s in one[p] for p in PAPER)]
            wins = [sum(sc[s] < min(table[p][s] for p in PAPER) for s in common)
                    for sc, table in ((o, one), (lt, long))]
            beat = f"{wins[0]} / {wins[1]} of {len(common)}"
        rows.append(f"| {name} | {len(o)} | {cell(o)} | {cell(lt)} | {beat} |")
    return [*rows, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["cartpole", "reacher2", "reacher3"])
    parser.add_argument("--seeds", default="500-505")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--ablations", nargs="*", default=[], choices=list(ABLATIONS),
                        help="also run each variant with these model settings (cart-pole)")
    parser.add_argument("--ablation-systems", nargs="*", default=["cartpole"])
    parser.add_argument("--report-only", action="store_true",
                        help="write the results from the runs there are, running none")
    parser.add_argument("--out", type=Path, default=ROOT / "outputs/benchmarks/method_design")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/method_design.md")
    args = parser.parse_args()
    a, b = (int(x) for x in args.seeds.split("-"))
    seeds = list(range(a, b + 1))
    names = {s: list(args.variants) + ([f"{v}+{a}" for a in args.ablations
                                         for v in args.variants if v != "random"]
                                        if s in args.ablation_systems else [])
             for s in args.systems}
    for system in args.systems:
        for name in names[system] if not args.report_only else []:
            run_variant(args.out, system, name, seeds)
    lines = ["# Choosing the new methods' defaults", "",
             "Chosen from these: `reach` scores its segment by the log-determinant "
             "(`method.objective=logdet`: on the 3-link reacher far better than the entropy "
             "sum, on the cart-pole a little worse); `mi` scores the whole rollout from x0 "
             "(`M = 0`, Info's form: its reach form, the last 10 of 41 or 61 steps, was worse "
             "on both systems). A variant marked `+delta` uses `model.target=delta`; its "
             "scores are on the default model's scale (random actions with the paper's "
             "model = 1). Seeds of a variant that are missing did not finish.", "",
             f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/method_design.py "
             f"--seeds {args.seeds}` (seeds of our own; the study uses 0-19). Scores: final "
             "RMSE / random's mean final RMSE, averaged over the GP-state dimensions (lower is "
             "better); mean ± std over seeds.", ""]
    for system in args.systems:
        lines += section(args.out, system, seeds, names[system])
    args.results.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
