"""The study package: its statistics against scipy and hand-computed values, its driver's
resume logic, and the docs it writes from a small study of known numbers."""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from scipy.stats import wilcoxon

from glx.methods.catalog import method_class
from glx.outputs import METRICS, Record, RunDescription, RunDir
from glx.study import compare, paper, sweep
from glx.study.__main__ import main as study_main
from glx.study.blocks import replace_block
from glx.study.runs import complete_runs, group_error_ratios, groups_by_method, runs_dir
from glx.study.stats import (
    Paired,
    error_ratios,
    holm,
    paired,
    random_baseline,
    two_sided,
    verdict,
)

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

DIMS = ("y", "theta")


def test_holm_against_hand_computed_values():
    # sorted: 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, 0.04*1 = 0.04 -> kept monotone 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    assert holm([]) == []


def test_paired_is_scipys_wilcoxon_and_the_exact_small_case():
    # five seeds, the claimed better side better on every one: the exact one-sided
    # signed-rank p is 1 / 2^5 (only the all-positive sign pattern reaches W+ = 15)
    better = {0: 1.0, 1: 2.0, 2: 3.0, 3: 4.0, 4: 5.0}
    worse = {s: v + 0.1 * (s + 1) for s, v in better.items()}
    test = paired(better, worse)
    assert test.seeds == 5 and test.wins == 5
    assert test.p == pytest.approx(1 / 32) and test.p_opposite == pytest.approx(1.0)
    assert test.better_by == pytest.approx(0.3)  # median of the gains 0.1..0.5
    assert verdict(test) == "yes" and verdict(paired(worse, better)) == "reversed"
    # mixed signs: scipy's own p on the gains; seeds only one side has are left out
    a = {0: 0.30, 1: 0.10, 2: 0.42, 3: 0.25, 4: 0.19, 5: 0.33, 9: 5.0}
    b = {0: 0.35, 1: 0.08, 2: 0.50, 3: 0.31, 4: 0.18, 5: 0.40, 7: 0.0}
    gains = [b[s] - a[s] for s in range(6)]
    mixed = paired(a, b)
    assert mixed.seeds == 6 and mixed.wins == 4
    assert mixed.p == pytest.approx(wilcoxon(gains, alternative="greater").pvalue)
    assert mixed.p_opposite == pytest.approx(wilcoxon(gains, alternative="less").pvalue)
    # higher is better (exploration): the gains flip
    assert paired(b, a, lower_is_better=False).p == pytest.approx(mixed.p)
    assert paired(a, a) == Paired(7, 0, 0.0, 1.0, 1.0)
    assert two_sided([1.0, 2.0], [1.0, 2.0]) == 1.0
    assert two_sided(list(a.values())[:6], list(b.values())[:6]) == pytest.approx(
        wilcoxon(gains).pvalue)


def test_standing_says_ahead_behind_or_level_by_the_paired_tests():
    from glx.study.beyond import standing

    # five seeds each: 'mi' lower than 'sepa' on every seed (exact one-sided p = 1/32),
    # higher than 'info' on every seed, tied in sign with 'glob' (alternating gains)
    mi = {s: 1.0 + s for s in range(5)}
    t = {"one-step": {"mi": mi, "sepa": {s: v + 0.1 * (s + 1) for s, v in mi.items()},
                      "info": {s: v - 0.1 * (s + 1) for s, v in mi.items()},
                      "glob": {s: v + (0.1 if s % 2 else -0.1) for s, v in mi.items()}},
         "long-term": {"mi": mi, "sepa": dict(mi)}}
    line = standing(t, "mi", ["sepa", "info", "glob", "iglob"])
    assert line == ("`mi` one-step ahead of sepa (p = 0.031); behind info (p = 0.031); "
                    "level with glob — long-term level with sepa")


def test_error_ratio_by_hand():
    random = {0: {"y": 2.0, "theta": 0.5}, 1: {"y": 4.0, "theta": 1.5}}
    base = random_baseline(random)
    assert base == {"y": 3.0, "theta": 1.0}
    finals = {0: {"y": 1.5, "theta": 0.25}, 3: {"y": 3.0, "theta": 2.0}}
    # seed 0: (1.5 / 3 + 0.25 / 1) / 2; seed 3: (3 / 3 + 2 / 1) / 2
    assert error_ratios(finals, base) == pytest.approx({0: 0.375, 3: 1.5})
    assert statistics.fmean(error_ratios(random, base).values()) == pytest.approx(1.0)


def test_replace_block_keeps_the_markers_and_refuses_a_missing_block():
    text = "a\n<!-- x:begin -->\nold\n<!-- x:end -->\nb\n"
    assert replace_block(text, "x", ["new", "lines"]) == (
        "a\n<!-- x:begin -->\nnew\nlines\n<!-- x:end -->\nb\n")
    with pytest.raises(ValueError, match="no block 'y'"):
        replace_block(text, "y", [])


# ------------------------------------------------------------- a small known study
METHODS = ("random", "sepa", "info", "glob", "iglob", "reach", "mi")
#: the final one-step RMSE of each method per dimension (long-term: twice that); seed s
#: adds 0.01 * s to every value, so the paired tests see consistent orderings
ONESTEP = {"random": (2.0, 1.0), "sepa": (1.0, 0.5), "info": (0.8, 0.4),
           "glob": (0.6, 0.45), "iglob": (0.7, 0.35), "reach": (0.5, 0.5), "mi": (0.4, 0.3)}


def _write_run(path: Path, method: str, seed: int, n_iter: int = 2,
               worse_by: float = 0.0) -> None:
    """A complete run dir of ``method`` on the cart-pole with known records (each final
    one-step RMSE ``worse_by`` higher)."""
    run = RunDir(path)
    path.mkdir(parents=True)
    cls = method_class(method)
    run.write_config(OmegaConf.create({
        "system_name": "cartpole", "seed": seed, "n_iter": n_iter, "rollout_length": 41,
        "system": {"_target_": "glx.systems.CartPole"},
        "method": {"_target_": f"{cls.__module__}.{cls.__name__}"}}))
    run.write_description(RunDescription(
        system_name="cartpole", feature_names=list(DIMS), feature_units=["m", "rad"],
        feature_labels=list(DIMS), box_names=list(DIMS), method=method, family=cls.family,
        order=cls.order, n_iter=n_iter, status="complete"))
    lines = []
    for i in range(1, n_iter + 1):
        scale = (n_iter + 1 - i)  # errors fall with the iterations to the table's at the end
        one = {d: scale * v + 0.01 * seed + worse_by
               for d, v in zip(DIMS, ONESTEP[method], strict=True)}
        record = Record(iteration=i, n_samples=41 * (i + 1), onestep_rmse=one,
                        onestep_mape=one, longterm_rmse={d: 2 * v for d, v in one.items()},
                        longterm_mape=one,
                        exploration_ratio=0.01 * (i + seed) + 0.001 * cls.order,
                        time={"fit": 0.5, "plan": 1.0, "execute": 0.1, "evaluate": 0.2})
        lines.append(record)
    import json
    (path / METRICS).write_text("".join(json.dumps(r.to_json()) + "\n" for r in lines))


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    results = tmp_path_factory.mktemp("results")
    runs = runs_dir(results, "cartpole")
    for method in METHODS:
        for seed in range(5):
            _write_run(runs / f"{method}_seed{seed}", method, seed)
    return results


def test_the_driver_runs_only_what_has_not_finished(study, tmp_path):
    runs = runs_dir(study, "cartpole")
    assert sweep.todo(runs, "sepa", [0, 3, 4, 7, 9]) == [7, 9]
    (runs / "sepa_seed4" / METRICS).write_text("")  # cut short: to run again
    try:
        assert sweep.todo(runs, "sepa", [0, 4]) == [4]
    finally:
        _rewrite = runs / "sepa_seed4"
        import shutil
        shutil.rmtree(_rewrite)
        _write_run(_rewrite, "sepa", 4)
    cmd = sweep.cell_command(["system=reacher3", "method=mi", "model.target=delta"], [7, 9],
                             tmp_path, 2)
    assert "seed=7,9" in cmd and "model.target=delta" in cmd and "resume=auto" in cmd
    assert f"hydra.sweep.dir={tmp_path}" in cmd and "hydra.launcher.n_jobs=2" in cmd
    assert "hydra/launcher=joblib" in cmd
    slurm = sweep.cell_command(["system=reacher3", "method=mi"], [7], tmp_path,
                               launcher="slurm")
    assert "hydra/launcher=slurm" in slurm and not any("n_jobs" in a for a in slurm)
    with pytest.raises(ValueError, match="launcher must be one of joblib, slurm"):
        sweep.cell_command([], [1], tmp_path, launcher="ray")
    assert sweep.parse_seeds("0-3") == [0, 1, 2, 3] and sweep.parse_seeds("5,2") == [5, 2]
    with pytest.raises(ValueError, match="a range a-b or a list"):
        sweep.parse_seeds("zero")


def test_error_ratios_of_the_study_by_hand(study):
    groups = groups_by_method(runs_dir(study, "cartpole"), "cartpole")
    assert set(groups) == set(METHODS)
    one = group_error_ratios(groups, "onestep_rmse")
    # random's mean final RMSE: 2 + 0.02 and 1 + 0.02 (seeds 0..4 add 0.00..0.04)
    seed = 3
    expected = statistics.fmean([(0.4 + 0.03) / 2.02, (0.3 + 0.03) / 1.02])
    assert one["mi"][seed] == pytest.approx(expected)
    assert statistics.fmean(one["random"].values()) == pytest.approx(1.0)
    assert sorted(complete_runs(runs_dir(study, "cartpole"), "glob")) == [0, 1, 2, 3, 4]


def test_a_run_dirs_config_reads_as_omegaconf_reads_it_and_its_records_once(tmp_path):
    # glx's copy is read by libyaml (fast): strings YAML 1.1 reads as other types ("yes",
    # "null", "~", "1e-6", a date) and OmegaConf's own ("???") must come back as written
    cfg = OmegaConf.create({"n_iter": 3, "noise": 1e-6, "big": 1e300, "inf": float("inf"),
                            "words": ["yes", "no", "null", "~", "1e-6", "0x10", "3:00",
                                      "2024-01-01", "???"],
                            "none": None, "deep": {"list": [1, 2.5, True]}})
    run = RunDir(tmp_path / "run")
    (tmp_path / "run").mkdir()
    run.write_config(cfg)
    assert run.config() == OmegaConf.to_container(cfg) and run.n_iter() == 3
    assert run.complete_records() is None  # no records yet
    _write_run(tmp_path / "done", "sepa", 0, n_iter=2)
    done = RunDir(tmp_path / "done")
    assert [r.iteration for r in done.complete_records()] == [1, 2] and done.is_complete()
    metrics = tmp_path / "done" / METRICS
    metrics.write_text(metrics.read_text()[:-20])  # the last line cut short by a kill
    assert done.complete_records() is None and not done.is_complete()


def test_the_docs_are_rebuilt_from_the_runs(study, tmp_path):
    """comparison.md, the docs' blocks and the README's headline from the small study; the
    headline's numbers and one paired verdict checked by hand."""
    docs, readme = tmp_path / "results.md", tmp_path / "README.md"
    docs.write_text("<!-- results:begin -->\n<!-- results:end -->\n"
                    "<!-- beyond:begin -->\n<!-- beyond:end -->\n")
    readme.write_text("x\n<!-- headline:begin -->\n<!-- headline:end -->\ny\n")
    lines = paper.write_docs(study, docs, readme)
    head = readme.read_text()
    mi = statistics.fmean(statistics.fmean([(0.4 + 0.01 * s) / 2.02, (0.3 + 0.01 * s) / 1.02])
                          for s in range(5))
    row = next(line for line in head.splitlines() if line.startswith("| mi |"))
    assert row == f"| mi | **{mi:.3g}** / **{mi:.3g}** |"  # the best on both (long-term: 2x)
    # every seed: glob's one-step error below sepa's, so "glob better than sepa" is yes
    assert any(line.startswith("| glob better than sepa | one-step | 5 | 5 |") and
               line.endswith("| yes |") for line in lines)
    text = docs.read_text()
    assert "**cart-pole** (5 seeds, 2 iterations" in text and "python -m glx.study docs" in text
    assert (study / "comparison.md").read_text().startswith("# glx against the paper")


def test_the_headline_waits_for_a_method_short_of_its_seeds():
    from glx.study.beyond import headline

    full, short = {0: 0.5, 1: 0.7, 2: 0.6}, {0: 0.4, 1: 0.2}
    tables = {s: {ms: {"random": {k: 1.0 for k in full}, "mi": full,
                       "opax": short if s == "reacher2" else full}
                   for ms in ("one-step", "long-term")} for s in ("cartpole", "reacher2")}
    lines = headline(tables)
    assert [line.split(" | ")[0] for line in lines[2:]] == ["| random", "| mi"]
    assert lines[3] == "| mi | **0.6** / **0.6** | **0.6** / **0.6** |"


def test_before_after_counts_worse_dimensions_with_and_without_holm(tmp_path):
    """Six seeds of sepa worse after on every dimension: each two-sided p is 2 / 2^6 (below
    0.05), four of them (two dimensions, one-step and long-term); Holm over the eight tests
    (glob's four unchanged) multiplies the smallest by 8: none survives."""
    before, after = tmp_path / "before", tmp_path / "after"
    for seed in range(6):
        for method in ("sepa", "glob"):
            _write_run(before / f"{method}_seed{seed}", method, seed)
            _write_run(after / f"{method}_seed{seed}", method, seed,
                       worse_by=0.1 + 0.01 * seed if method == "sepa" else 0.0)
    lines, worse, worse_holm = compare.before_after(before, after, ["sepa", "glob"])
    assert (worse, worse_holm) == (4, 0)
    assert "### sepa: final onestep rmse, 6 seeds" in lines
    row = next(line for line in lines if line.startswith("| p (two-sided) |"))
    assert row == f"| p (two-sided) | {2 / 64:.2g} | {2 / 64:.2g} |"
    assert compare.before_after(before, before, ["sepa"])[1:] == (0, 0)


def test_the_command_line_refuses_bad_input_in_one_line(study, capsys):
    for argv, said in [(["run", "--methods", "mien"], "method 'mien': no such method"),
                       (["run", "nosystem"], "system 'nosystem': no such system"),
                       (["run", "--seeds", "a-b"], "seeds must be a range"),
                       (["compare", "/nonexistent", str(study), "--methods", "sepa",
                         "--results", "x.md"], "before '/nonexistent' is no directory")]:
        with pytest.raises(SystemExit) as stop:
            study_main(argv)
        err = capsys.readouterr().err
        assert stop.value.code == 2 and err.count("\n") == 1 and said in err, err


def test_the_closed_loop_table_reads_the_records_by_hand():
    from types import SimpleNamespace as NS

    from glx.study.beyond import closed_loop

    def group(plans, plan_s):
        """One run per seed, one record per iteration with its plan info."""
        return NS(runs=[NS(records=[NS(plan=p, time={"plan": plan_s}) for p in plans])
                        for _ in range(3)])

    opened = group([{"target_closest_distance": 0.5, "target_reached": False,
                     "segment_start_error": 1.0},
                    {"target_closest_distance": 0.2, "target_reached": True,
                     "segment_start_error": 0.6}], 1.0)
    closed = group([{"target_closest_distance": 0.1, "target_reached": True,
                     "segment_start_error": 0.2,
                     "replan/count": 4},
                    {"target_closest_distance": 0.3, "target_reached": False,
                     "segment_start_error": 0.4,
                     "replan/count": 2}], 3.0)
    t = {m: {"sepa": {s: 1.0 + s for s in range(3)}} for m in ("one-step", "long-term")}
    ct = {m: {"sepa": {s: 0.5 + s for s in range(3)}} for m in ("one-step", "long-term")}
    lines = closed_loop({"sepa": opened}, {"sepa": closed}, t, ct)
    # reached within 0.25: open 1 of 2 (50 %), closed 1 of 2; median segment-start error
    # 0.8 / 0.3; re-plans (4 + 2) / 2 = 3; plan s per run: 2 iterations x 1 s / x 3 s
    assert "| sepa | 50 % / 50 % | 0.80 / 0.30 | 3.0 | 2.0 / 6.0 |" in lines
    assert any(line.startswith("| sepa | one-step | 3 | +0.5 |") for line in lines)


def test_the_calibration_table_pools_the_final_records_by_hand():
    from types import SimpleNamespace as NS

    from glx.study.beyond import calibration

    def run(n, rms, nlpd):
        old = NS(calibration={"edges": [0.0, 1.0], "n": [9, 9], "rms_z": [9.0, 9.0]},
                 onestep_nlpd={"a": 9.0})
        return NS(records=[old, NS(calibration={"edges": [0.0, 1.0], "n": n, "rms_z": rms},
                                   onestep_nlpd=nlpd)])

    groups = {"sepa": NS(runs=[run([3, 1], [1.0, 2.0], {"a": -1.0, "b": -3.0}),
                               run([1, 0], [3.0, None], {"a": 0.0, "b": 0.0})]),
              "info": NS(runs=[NS(records=[NS(calibration=None, onestep_nlpd=None)])])}
    lines = calibration(groups, ["sepa", "info"])
    # the final records only: bin 0 sqrt((3 * 1 + 1 * 9) / 4) = sqrt(3) over 4 of 5 points,
    # bin 1 2.0 over 1 of 5; NLPD mean over dimensions (-2, 0), then over seeds: -1
    assert "| sepa | 2 | 1.73 (80%) | 2.00 (20%) | -1 |" in lines
    assert not any(line.startswith("| info") for line in lines)  # no record: not shown
    assert calibration({"info": groups["info"]}, ["info"]) == []
