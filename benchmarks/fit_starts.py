"""When do the exact fit's fresh starts stop paying? Fits along a growing data set.

    python benchmarks/fit_starts.py [--systems cartpole reacher2 reacher3] [--n-max 1037]

For each system, random-action data grow by one rollout (``rollout_length``) at a
time, as in a run, and two models follow the same chain of refits: one with glx's
starts (the initial values, the previous fit, random ones: ``model.fit_starts``), one
from the previous fit alone (``model.fit_warm_above=0``). Per size: both fits' times
and the relative gap of eq. 3 (positive: the fresh starts found more). Writes
``benchmarks/results/fit_starts.md``; ``model.fit_warm_above`` is chosen from it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

import glx
from glx.build import build
from glx.threads import thread_limits

ROOT = Path(__file__).resolve().parents[1]


def chain(system_name: str, n_max: int, seed: int) -> list[tuple[int, float, float, float]]:
    """``(N, fit s with the starts, fit s from the previous fit alone, relative gap)``."""
    base = [f"system={system_name}", "method=random"]
    system, full, _, _ = build(glx.compose([*base, "model.fit_warm_above=null"]))
    _, warm, _, _ = build(glx.compose([*base, "model.fit_warm_above=0"]))
    step = int(glx.compose(base).rollout_length)
    gen = torch.Generator().manual_seed(seed)
    actions = system.sample_actions(n_max, gen)
    f = system.features(system.rollout(actions))
    rows = []
    for n in range(step, n_max + 1, step):
        out = []
        for model in (full, warm):
            t = time.perf_counter()
            report = model.fit(f[:n], actions[:n], f[1:n + 1])
            out.append((report["mll"], time.perf_counter() - t))
        rows.append((n, out[0][1], out[1][1], (out[0][0] - out[1][0]) / abs(out[0][0])))
        print(system_name, *(f"{v:.3g}" for v in rows[-1]), flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["cartpole", "reacher2", "reacher3"])
    parser.add_argument("--n-max", type=int, default=1037)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/fit_starts.md")
    args = parser.parse_args()
    lines = ["# When the exact fit's fresh starts stop paying", "",
             f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/fit_starts.py "
             f"--n-max {args.n_max} --seed {args.seed}` (one thread): random-action data "
             "growing by one rollout at a time; the same chain of refits with glx's starts "
             "(initial values, previous fit, a random start) and from the previous fit alone. "
             "Gap: relative eq. 3 the starts gained.", ""]
    with thread_limits(1):
        for name in args.systems:
            rows = chain(name, args.n_max, args.seed)
            lines += [f"## {name}", "", "| N | fit s, all starts | fit s, previous fit alone "
                      "| eq. 3 gained by the starts (relative) |", "|---|---|---|---|",
                      *(f"| {n} | {a:.2f} | {b:.2f} | {g:.1e} |" for n, a, b, g in rows), ""]
    args.results.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
