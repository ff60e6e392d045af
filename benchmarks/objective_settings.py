"""Closed-loop intervals, ``mi`` with delta targets, and the objectives' settings, measured.

    python benchmarks/objective_settings.py --runs DIR [--jobs 2] [--only NAME ...]
                                            [--systems SYSTEM ...]
    python benchmarks/objective_settings.py --runs DIR --report-only

Five experiments, each through ``python -m glx.study run`` (resumable) into ``DIR``, and
``benchmarks/results/objective_settings.md``:

1. **The re-plan interval** ``execution.replan_every=k`` on the cart-pole (seeds 0-19,
   Sepa, iGlob, reach): k = 5 and 20 here; k = 10 and open loop are the study's own runs
   (``results/cartpole/runs_closed``, ``results/cartpole/runs``).
2. **``mi`` with delta targets on the cart-pole** (seeds 0-19), where the study found it
   worse than each of the paper's methods with the same model: a reference set of 1024
   points instead of 256 (too coarse for the delta outputs?), 800 L-BFGS-B iterations
   instead of 200 (restarts that stop early?), a reference set drawn per run seed
   instead of the fixed one (one unlucky set?); and the limit of a reference set that
   pins the GP down: once ``f(Z_R)`` determines ``f`` along the rollout,
   ``I(y_tau; f(Z_R))`` is the rollout's joint information ``I(y_tau; f)``, Info's
   ``method.objective=logdet`` (``info_logdet``); against the study's ``runs_delta``.
3. **The objectives' settings** on seeds of their own (500-509; cart-pole and 3-link
   reacher): a planning noise floor (``method.noise_floor=0.01``) for info, mi and reach;
   mi's reference set per run seed; imspe's fixed (4242) and redrawn each iteration
   against its default per-seed set; reach's segment conditioned on its first M steps
   (``objective=logdet_given_prefix``).
4. **OPAX without its hallucinated controls** on the cart-pole (seeds 0-19,
   ``method.beta=0``), against the study's OPAX and Info: is the hallucination what puts
   OPAX behind Info?
5. **``mi`` against its limit with the default targets** (``info_logdet_next``: Info's
   ``method.objective=logdet`` on the cart-pole and the 3-link reacher, seeds 0-19),
   against the study's ``mi`` and the paper's four: does ``mi``'s reference set add
   anything to the rollout's joint information where it wins (the 3-link reacher)?

Every number is the study's error ÷ random (``glx.study.stats``: final RMSE per dimension
over the default model's random runs, averaged), and every comparison a one-sided paired
Wilcoxon test over the seeds both sides have, both ways, with Holm's adjustment over each
table's tests.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

from glx.outputs import REACHED_WITHIN
from glx.study.runs import complete_runs, runs_dir
from glx.study.stats import FAMILIES, error_ratios, holm, paired, random_baseline

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
PAPER = ("sepa", "info", "glob", "iglob")
#: name -> (systems, seeds, methods, setting, overrides)
RUNS = {
    "k5": (("cartpole",), "0-19", ("sepa", "iglob", "reach"), None,
           ("execution.replan_every=5",)),
    "k20": (("cartpole",), "0-19", ("sepa", "iglob", "reach"), None,
            ("execution.replan_every=20",)),
    "mi_r1024": (("cartpole",), "0-19", ("mi",), "delta", ("method.n_reference=1024",)),
    "mi_maxiter800": (("cartpole",), "0-19", ("mi",), "delta", ("planner.maxiter=800",)),
    "mi_seeded": (("cartpole",), "0-19", ("mi",), "delta", ("method.reference_seed=${seed}",)),
    "info_logdet": (("cartpole",), "0-19", ("info",), "delta", ("method.objective=logdet",)),
    "info_logdet_next": (("cartpole", "reacher3"), "0-19", ("info",), None,
                         ("method.objective=logdet",)),
    "settings_base": (("cartpole", "reacher3"), "500-509", ("random", "info", "mi", "reach",
                                                            "imspe"), None, ()),
    "settings_floor": (("cartpole", "reacher3"), "500-509", ("info", "mi", "reach"), None,
                       ("method.noise_floor=0.01",)),
    "settings_seeded": (("cartpole", "reacher3"), "500-509", ("mi",), None,
                        ("method.reference_seed=${seed}",)),
    "settings_fixed": (("cartpole", "reacher3"), "500-509", ("imspe",), None,
                       ("method.reference_seed=4242",)),
    "settings_redraw": (("cartpole", "reacher3"), "500-509", ("imspe",), None,
                        ("method.redraw=true",)),
    "settings_prefix": (("cartpole", "reacher3"), "500-509", ("reach",), None,
                        ("method.objective=logdet_given_prefix",)),
    "opax_beta0": (("cartpole",), "0-19", ("opax",), None, ("method.beta=0",)),
}
#: every system some experiment runs
SYSTEMS = tuple(dict.fromkeys(s for systems, *_ in RUNS.values() for s in systems))


def run(out: Path, jobs: int, only: list[str], only_systems: list[str]) -> None:
    for name, (systems, seeds, methods, setting, overrides) in RUNS.items():
        systems = tuple(s for s in systems if not only_systems or s in only_systems)
        if (only and name not in only) or not systems:
            continue
        cmd = [sys.executable, "-m", "glx.study", "run", *systems, "--seeds", seeds,
               "--methods", *methods, "--results", str(out / name), "--only-runs",
               "--jobs", str(jobs), *(["--setting", setting] if setting else []),
               "--override", "progress=false", *overrides]
        subprocess.run(cmd, cwd=ROOT, check=False)


def ratios(runs: Path, method: str, base: dict[str, dict[str, float]]
           ) -> dict[str, dict[int, float]]:
    """``{family: {seed: error ÷ random}}`` of one method's complete runs."""
    done = complete_runs(runs, method)
    return {f: error_ratios({s: getattr(r[-1], f) for s, r in done.items()}, base[f])
            for f in FAMILIES}


def baseline(runs: Path) -> dict[str, dict[str, float]] | None:
    rnd = complete_runs(runs, "random")
    if not rnd:
        return None
    return {f: random_baseline({s: getattr(r[-1], f) for s, r in rnd.items()}) for f in FAMILIES}


def _mean(values: dict[int, float]) -> str:
    return f"{statistics.fmean(values.values()):.3g}" if values else "–"


def versus(rows: list[tuple], label: str, mine: dict[str, dict[int, float]],
           other: dict[str, dict[int, float]], other_label: str) -> None:
    """The comparisons "``label`` better than ``other_label``" on both errors, added to
    ``rows`` (``table`` writes them)."""
    for f, name in zip(FAMILIES, ("one-step", "long-term"), strict=True):
        if mine[f] and other[f]:
            rows.append((label, other_label, name, _mean(mine[f]), _mean(other[f]),
                         paired(mine[f], other[f])))


def table(rows: list[tuple]) -> list[str]:
    """The comparisons as a markdown table, with Holm's adjusted p over the table's
    tests, both directions of each."""
    adjusted = holm([p for *_, t in rows for p in (t.p, t.p_opposite)])
    lines = ["| variant | against | error | seeds | variant's error ÷ random | other's | "
             "variant better on | p (variant better) | p (other better) | Holm: variant "
             "better | Holm: other better |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, (label, other, name, mine, theirs, t) in enumerate(rows):
        lines.append(f"| {label} | {other} | {name} | {t.seeds} | {mine} | {theirs} | "
                     f"{t.wins} | {t.p:.2g} | {t.p_opposite:.2g} | {adjusted[2 * k]:.2g} | "
                     f"{adjusted[2 * k + 1]:.2g} |")
    return lines


def interval_section(out: Path, base: dict[str, dict[str, float]]) -> list[str]:
    rows: list[tuple] = []
    for m in ("sepa", "iglob", "reach"):
        open_loop = ratios(runs_dir(RESULTS, "cartpole"), m, base)
        for label, runs in (("k=5", runs_dir(out / "k5", "cartpole")),
                            ("k=10", runs_dir(RESULTS, "cartpole", "closed")),
                            ("k=20", runs_dir(out / "k20", "cartpole"))):
            versus(rows, f"{m}, {label}", ratios(runs, m, base), open_loop, f"{m}, open loop")
    return ["## 1. The re-plan interval on the cart-pole", "",
            "Seeds 0-19; k = 10 and open loop are the study's runs.", "", *table(rows), "",
            *interval_effects(out)]


def interval_effects(out: Path) -> list[str]:
    """What the interval changes besides the errors: the final exploration ratio (eq. 25;
    mean over seeds, and the one-sided paired p that it is lower than open loop's), the
    share of steered targets reached and the model's error where the informative segment
    starts (box half-widths, median over every iteration of every seed: the study's
    statistics, ``glx.study.beyond.reach_stats``), and the median planning seconds a run."""
    rows = ["| method | k | seeds | exploration ratio | p (lower than open loop) | targets "
            f"reached within {REACHED_WITHIN} | segment-start error | plan s / run |",
            "|---|---|---|---|---|---|---|---|"]
    for m in ("sepa", "iglob", "reach"):
        open_loop = None
        for label, runs in (("open loop", runs_dir(RESULTS, "cartpole")),
                            ("20", runs_dir(out / "k20", "cartpole")),
                            ("10", runs_dir(RESULTS, "cartpole", "closed")),
                            ("5", runs_dir(out / "k5", "cartpole"))):
            done = complete_runs(runs, m)
            if not done:
                continue
            plans = [x.plan for r in done.values() for x in r if x.plan]
            ratios_ = {seed: r[-1].exploration_ratio for seed, r in done.items()}
            explore = statistics.fmean(ratios_.values())
            lower = "–" if open_loop is None else f"{paired(ratios_, open_loop).p:.2g}"
            open_loop = ratios_ if open_loop is None else open_loop
            reached = [p["target_reached"] for p in plans if "target_reached" in p]
            start = [p["segment_start_error"] for p in plans if "segment_start_error" in p]
            plan = statistics.median(sum(x.time["plan"] for x in r) for r in done.values())
            rows.append(f"| {m} | {label} | {len(done)} | {explore:.4f} | {lower} | "
                        f"{f'{statistics.fmean(reached):.0%}' if reached else '–'} | "
                        f"{statistics.median(start):.2f} | {plan:.0f} |")
    return ["What the interval changes besides the errors (reach's segment is its scored "
            "one; it steers to no target):", "", *rows, ""]


def against_mi_and_paper(rows: list[tuple], label: str, mine: dict[str, dict[int, float]],
                         study_mi: dict[str, dict[int, float]],
                         paper: dict[str, dict[str, dict[int, float]]]) -> None:
    """``versus`` the study's ``mi``, then each of the paper's four (``paper``)."""
    versus(rows, label, mine, study_mi, "mi (study)")
    for p in PAPER:
        versus(rows, label, mine, paper[p], p)


def mi_delta_section(out: Path, base: dict[str, dict[str, float]]) -> list[str]:
    delta = runs_dir(RESULTS, "cartpole", "delta")
    rows: list[tuple] = []
    study_mi = ratios(delta, "mi", base)
    paper = {p: ratios(delta, p, base) for p in PAPER}
    for name, method in (("mi_r1024", "mi"), ("mi_maxiter800", "mi"), ("mi_seeded", "mi"),
                         ("info_logdet", "info")):
        mine = ratios(runs_dir(out / name, "cartpole", "delta"), method, base)
        against_mi_and_paper(rows, name, mine, study_mi, paper)
    for p in PAPER:
        versus(rows, "mi (study)", study_mi, paper[p], p)
    return ["## 2. `mi` with `model.target=delta` on the cart-pole", "",
            "Seeds 0-19, every side with delta targets, on the default model's random scale.",
            "", *table(rows), ""]


def settings_section(out: Path) -> list[str]:
    header = ["## 3. The objectives' settings", "", "Seeds 500-509, against the defaults.", ""]
    lines = list(header)
    pairs = [("settings_floor", m, "noise_floor=0.01") for m in ("info", "mi", "reach")]
    pairs += [("settings_seeded", "mi", "reference per seed"),
              ("settings_fixed", "imspe", "reference fixed (4242)"),
              ("settings_redraw", "imspe", "reference redrawn"),
              ("settings_prefix", "reach", "logdet_given_prefix")]
    for system in ("cartpole", "reacher3"):
        base = baseline(runs_dir(out / "settings_base", system))
        if base is None:
            continue
        rows: list[tuple] = []
        for name, m, label in pairs:
            versus(rows, f"{m}, {label}", ratios(runs_dir(out / name, system), m, base),
                   ratios(runs_dir(out / "settings_base", system), m, base), f"{m}, default")
        lines += [f"### {system}", "", *table(rows), ""]
    if lines == header:  # no system has its default runs
        names = " ".join(dict.fromkeys(["settings_base", *(name for name, *_ in pairs)]))
        lines += ["Not run yet: `python benchmarks/objective_settings.py --runs DIR --only "
                  f"{names}`.", ""]
    return lines


def opax_section(out: Path, base: dict[str, dict[str, float]]) -> list[str]:
    """OPAX without its hallucination (``beta = 0``: the mean rollout, where its
    ``sum log(1 + sigma^2 / sigma_n^2)`` is twice Info's entropy sum less a constant) against
    the study's OPAX (``beta = 2``) and Info."""
    mine = ratios(runs_dir(out / "opax_beta0", "cartpole"), "opax", base)
    if not any(mine.values()):
        return []
    rows: list[tuple] = []
    study = runs_dir(RESULTS, "cartpole")
    versus(rows, "opax, beta=0", mine, ratios(study, "opax", base), "opax (study, beta=2)")
    versus(rows, "opax, beta=0", mine, ratios(study, "info", base), "info (study)")
    return ["## 4. OPAX without its hallucinated controls on the cart-pole", "",
            "Seeds 0-19: `method.beta=0` makes OPAX plan Info's problem (its information "
            "along the mean rollout is twice Info's entropy sum less a constant), with "
            "the hallucinated controls left as idle variables.", "", *table(rows), ""]


def limit_section(out: Path) -> list[str]:
    """``mi`` against its dense-reference limit (Info's joint information, ``logdet``)
    with the default targets, per system on its own random scale, and the limit against
    the paper's four."""
    lines: list[str] = []
    for system in RUNS["info_logdet_next"][0]:
        study = runs_dir(RESULTS, system)
        base = baseline(study)
        mine = ratios(runs_dir(out / "info_logdet_next", system), "info", base) if base else {}
        if not any(mine.values()):
            continue
        rows: list[tuple] = []
        against_mi_and_paper(rows, "info_logdet", mine, ratios(study, "mi", base),
                             {p: ratios(study, p, base) for p in PAPER})
        lines += [f"### {system}", "", *table(rows), ""]
    if not lines:
        return []
    return ["## 5. `mi` against its limit, the rollout's joint information", "",
            "Seeds 0-19, default targets: `method=info method.objective=logdet` is what "
            "`mi` maximises once its reference set pins the GP down along the rollout "
            "(`benchmarks/results/reference_coverage.md` measures how far 256 points are "
            "from that).", "", *lines]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, required=True)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--only", nargs="+", default=[], metavar="NAME",
                        help=f"run only these experiments: {', '.join(RUNS)}")
    parser.add_argument("--systems", nargs="+", default=[], metavar="SYSTEM",
                        help=f"run only these of each experiment's systems: {', '.join(SYSTEMS)}")
    parser.add_argument("--intro", type=Path, help="findings (markdown) put above the tables")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/objective_settings.md")
    args = parser.parse_args()
    unknown = [n for n in args.only if n not in RUNS]
    if unknown:
        parser.error(f"--only {' '.join(unknown)}: no such experiment; one of {', '.join(RUNS)}")
    unknown = [s for s in args.systems if s not in SYSTEMS]
    if unknown:
        parser.error(f"--systems {' '.join(unknown)}: no experiment runs it; one of "
                     f"{', '.join(SYSTEMS)}")
    if not args.report_only:
        run(args.runs, args.jobs, args.only, args.systems)
    intro = args.intro.read_text().rstrip().splitlines() if args.intro else []
    # the study's cart-pole random runs: the scale of every cart-pole table but the settings'
    base = baseline(runs_dir(RESULTS, "cartpole"))
    first = [*interval_section(args.runs, base), *mi_delta_section(args.runs, base)] if base else []
    opax = opax_section(args.runs, base) if base else []
    lines = ["# Closed-loop intervals, mi with delta targets, the objectives' settings", "",
             f"`python benchmarks/objective_settings.py --runs {args.runs}` (two runs at a time "
             "on this 2-core machine).", "", *intro, "", *first, *settings_section(args.runs),
             *opax, *limit_section(args.runs)]
    args.results.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
