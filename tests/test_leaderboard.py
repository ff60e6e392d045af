"""The benchmark: its suite files, its driver's resume logic, and the leaderboard rebuilt
from a small committed sweep (tests/data/bench/: 2 tasks × 4 entries × 3 seeds, two
iterations each) with one task's ranks and one entry's mean rank recomputed by hand from
the runs' metrics.jsonl."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from glx.methods.catalog import field_methods, paper_methods
from glx.study import leaderboard as lb
from glx.study import sweep
from glx.study.__main__ import main as study_main
from glx.study.bench import blind_tasks, duration, prior_line, still_to_run, task_table
from glx.study.runs import SETTINGS
from glx.study.stats import holm
from glx.study.suite import Entry, load_suite

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

DATA = Path(__file__).parent / "data" / "bench"
SUITE, RUNS = DATA / "suite.yaml", DATA / "runs"


@pytest.fixture(scope="module")
def board() -> lb.Board:
    return lb.leaderboard(load_suite(SUITE, check=False), RUNS)


def _records(task: str, entry: str, seed: int) -> list[dict]:
    method, _, setting = entry.partition("+")
    path = RUNS / task / (f"runs_{setting}" if setting else "runs") / f"{method}_seed{seed}"
    return [json.loads(line) for line in (path / "metrics.jsonl").read_text().splitlines()]


def _score_by_hand(task: str, entry: str, seeds=(0, 1, 2)) -> float:
    """The mean over seeds of (one-step area + long-term area) / 2, every step written out."""
    scores = []
    for seed in seeds:
        areas = []
        for family in ("onestep_rmse", "longterm_rmse"):
            finals = [_records(task, "random", s)[-1][family] for s in seeds]
            base = {d: sum(f[d] for f in finals) / len(finals) for d in finals[0]}
            curve = [sum(r[family][d] / base[d] for d in base) / len(base)
                     for r in _records(task, entry, seed) if r["iteration"] >= 1]
            areas.append(sum(curve) / len(curve))
        scores.append((areas[0] + areas[1]) / 2)
    return sum(scores) / len(scores)


def test_the_ranks_of_one_task_and_a_mean_rank_by_hand(board):
    entries = ["random", "sepa", "greedy", "sepa+closed"]
    for task in ("double_integrator", "pendulum"):
        by_hand = {e: _score_by_hand(task, e) for e in entries}
        for e in entries:  # the same sums in another order: a few ulps apart at most
            assert board.mean_score(task, e) == pytest.approx(by_hand[e], rel=1e-12)
        order = sorted(entries, key=by_hand.__getitem__)
        assert [board.task_ranks["score"][task][e] for e in order] == [1, 2, 3, 4]
    # greedy: 3rd on the double integrator, 1st on the pendulum (by the sums above)
    mine = [sorted(entries, key=lambda e, t=t: _score_by_hand(t, e)).index("greedy") + 1
            for t in ("double_integrator", "pendulum")]
    assert board.rank["score"]["greedy"] == pytest.approx(statistics.fmean(mine))
    assert board.order()[-1] == "random"  # every method beats random on both tasks here


def test_the_nlpd_columns_are_medians_over_seeds_by_hand(board):
    # pendulum's sepa+closed: one seed's NLPD (2.73) is far from the other two (3.27, 3.35),
    # so the mean over seeds (3.12) and the median (3.27) differ in the table's 3 digits
    table = task_table(board, "pendulum")
    rows = {row.split(" | ")[0].strip("| "): row.split(" | ") for row in table}
    header = rows["entry"]
    for entry in ("sepa+closed", "sepa", "random"):
        for column, family in (("NLPD", "onestep_nlpd"),
                               ("reachable NLPD", "reachable_onestep_nlpd")):
            finals = [_records("pendulum", entry, seed)[-1][family] for seed in (0, 1, 2)]
            by_hand = statistics.median(sum(f.values()) / len(f) for f in finals)
            assert rows[entry][header.index(column)] == f"{by_hand:.3g}", (entry, column)


def test_ranks_share_places_on_ties():
    assert lb.ranks({"a": 1.0, "b": 2.0, "c": 2.0, "d": 3.0}) == {
        "a": 1, "b": 2.5, "c": 2.5, "d": 4}
    assert lb.ranks({"x": 0.5}) == {"x": 1} and lb.ranks({}) == {}


def test_the_leader_is_tested_against_everyone_with_holm(board):
    tests = lb.leader_tests(board)
    leader = board.order()[0]
    assert {(t, o) for t, o, *_ in tests} == {
        (t, o) for t in board.tasks for o in board.order()[1:]}
    ps = [row[5] for row in tests]
    # three seeds, every gain of one sign: the smallest one-sided Wilcoxon p is 1/8
    assert min(ps) >= 1 / 8 - 1e-12
    assert [row[6] for row in tests] == pytest.approx(holm(ps))
    assert all(o != leader for _, o, *_ in tests)


def test_the_areas_are_means_of_the_curves(board):
    res = board.results["pendulum"]["sepa"]
    for seed in res.seeds:
        curve = res.curves["reachable one-step"][seed]
        assert res.area("reachable one-step")[seed] == pytest.approx(statistics.fmean(curve))
        assert len(curve) == 2  # iterations 1 and 2
    assert res.samples == [24, 36]
    one = res.area("one-step")
    assert res.score()[0] == pytest.approx((one[0] + res.area("long-term")[0]) / 2)


def test_the_command_rebuilds_the_leaderboard_and_the_figures(tmp_path):
    doc, readme = tmp_path / "benchmark.md", tmp_path / "README.md"
    doc.write_text("# B\n<!-- leaderboard:begin -->\n<!-- leaderboard:end -->\nrest\n")
    readme.write_text("<!-- bench:begin -->\n<!-- bench:end -->\n")
    figures = tmp_path / "bench"
    assert study_main(["bench", "--suite", str(SUITE), "--results", str(RUNS),
                       "--only-board", "--doc", str(doc), "--figures", str(figures),
                       "--readme", str(readme)]) == 0
    text = doc.read_text()
    assert "| sepa+closed |" in text and "### Mean ranks" in text and text.endswith("rest\n")
    assert "A model that has learnt nothing" in text
    assert "![curves, pendulum](bench/pendulum.png)" in text
    assert {p.name for p in figures.iterdir()} == {"double_integrator.png", "pendulum.png",
                                                   "ranks.png"}
    front = readme.read_text()
    assert "| 1 |" in front and "![ranks per task](bench/ranks.png)" in front
    assert "At most 20% of the entries beat a model that has learnt nothing" in front


def test_the_driver_runs_only_the_seeds_not_finished(monkeypatch):
    calls = []
    monkeypatch.setattr(sweep.subprocess, "run", lambda cmd, **kw: calls.append(cmd))
    suite = load_suite(SUITE, check=False)
    assert sweep.run_bench(suite, RUNS) == 0 and calls == []  # all done
    more = load_suite(SUITE, ["seeds=4"], tasks=["pendulum"], methods=["random", "sepa+closed"],
                      check=False)
    assert sweep.run_bench(more, RUNS) == 2  # the mock runs nothing: both cells unfinished
    first = calls[0]
    assert "seed=3" in first and "system.task=pendulum/swingup" in first
    assert f"hydra.sweep.dir={RUNS / 'pendulum' / 'runs'}" in first
    assert SETTINGS["closed"] in calls[1] and "method=sepa" in calls[1]
    assert f"hydra.sweep.dir={RUNS / 'pendulum' / 'runs_closed'}" in calls[1]


def test_the_default_suite_covers_the_issue():
    suite = load_suite("default", check=False)
    systems = [next(o.split("=")[1] for o in t.overrides if o.startswith("system="))
               for t in suite.tasks]
    assert len(suite.tasks) >= 8 and systems.count("dmc") >= 5
    assert {"cartpole", "reacher2", "reacher3"} <= set(systems)
    names = {e.name for e in suite.entries}
    assert {"random", *paper_methods(), *field_methods(), "reach", "mi"} <= names
    assert all(t.why for t in suite.tasks)
    paper = [suite.task(name) for name in ("cartpole", "reacher2", "reacher3")]
    assert all(len(t.seeds) == 20 for t in paper) and all(len(t.seeds) >= 10
                                                          for t in suite.tasks)
    with pytest.raises(KeyError, match="nope"):
        suite.task("nope")


@pytest.mark.parametrize("kwargs, message", [
    ({"tasks": ["nope"]}, "task 'nope': not in suite"),
    ({"methods": ["random", "sepo"]}, "method 'sepo': no such method"),
    ({"methods": ["random", "sepa+open"]}, "no such setting 'open'; one of delta"),
    ({"methods": ["sepa"]}, "methods must include 'random'"),
    ({"sets": ["seeds=0"]}, "seeds must be a count >= 1"),
    ({"sets": ["tasks.pendulum.overrides=[method=sepa]"]}, "a task sets no method or seed"),
    ({"sets": ["methods=["]}, "suite suite.yaml: "),
])
def test_bad_suites_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")) as err:
        load_suite(SUITE, check=False, **kwargs)
    assert "\n" not in str(err.value)


def test_a_task_is_built_before_any_run():
    with pytest.raises(ValueError, match="tasks.double_integrator: .*n_iter must be a positive"):
        load_suite(SUITE, ["tasks.double_integrator.overrides=[system=double_integrator,"
                           "n_iter=0]"], tasks=["double_integrator"], methods=["random"])
    with pytest.raises(ValueError, match="tasks.double_integrator: system=nope: no such option"):
        load_suite(SUITE, ["tasks.double_integrator.overrides=[system=nope]"],
                   tasks=["double_integrator"], methods=["random"])


def test_an_entry_names_its_runs():
    entry = Entry.parse("iglob+closed")
    assert (entry.method, entry.setting) == ("iglob", "closed")
    assert entry.overrides == ["method=iglob", SETTINGS["closed"]]
    task = load_suite(SUITE, check=False).tasks[0]
    assert entry.run_dir(Path("r"), task, 4) == Path("r/double_integrator/runs_closed/iglob_seed4")


def test_separation_counts_the_pairs_told_apart(board):
    told, told_holm, pairs = lb.separation(board, "pendulum")
    assert pairs == 6  # 4 entries
    # three seeds: no two-sided Wilcoxon p can fall below 2/8, so none is told apart
    assert told == told_holm == 0
    # six seeds, one entry lower on every one: two-sided p = 2/2^6 = 0.031 < 0.05
    def result(offset):
        res = lb.Result(samples=[1])
        for m in ("one-step", "long-term"):
            res.curves[m] = {s: [1.0 + offset + 0.01 * s] for s in range(6)}
        res.seconds = {s: 1.0 for s in range(6)}
        return res
    fake = lb.Board(board.suite, {"t": {"a": result(0.0), "b": result(0.1),
                                        "c": result(0.1)}}, {}, {}, {})
    assert lb.separation(fake, "t") == (2, 0, 3)  # a-b, a-c; Holm: 3 x 0.031 > 0.05


def test_the_ranked_block_is_the_largest_fully_scored_one():
    # a: three entries, b: two, c (just started): random only. Candidates: k=1 -> 3 tasks
    # x {random} = 3 cells; k=2 -> {a, b} x {random, sepa} = 4; k=3 -> {a} x 3 = 3
    means = {"a": {"random": 1.0, "sepa": 0.5, "greedy": 0.7},
             "b": {"random": 1.0, "sepa": 0.4, "greedy": None}, "c": {"random": 1.0}}
    entries = ["random", "sepa", "greedy"]
    assert lb.ranked_block(means, entries) == (["a", "b"], ["random", "sepa"])
    # a tie in cells goes to more tasks: k=1 -> 2 x 1, k=2 -> 1 x 2
    assert lb.ranked_block({"a": {"random": 1.0, "sepa": 0.5}, "b": {"random": 1.0}},
                           entries) == (["a", "b"], ["random"])
    assert lb.ranked_block({}, entries) == ([], [])
    # the best block need not be "every task with at least k entries": a and c share
    # {random, sepa} (2 x 2 = 4 cells), all three only {random} (3)
    split = {"a": {"random": 1.0, "sepa": 0.5}, "b": {"random": 1.0, "greedy": 0.5},
             "c": {"random": 1.0, "sepa": 0.4}}
    assert lb.ranked_block(split, entries) == (["a", "c"], ["random", "sepa"])
    # three majorities that share no task: the plain largest block (2 x 2 three ways;
    # the suite's order picks a and b)
    apart = {"a": {"random": 1.0, "sepa": 0.5, "greedy": 0.5},
             "b": {"random": 1.0, "sepa": 0.5, "opax": 0.5},
             "c": {"random": 1.0, "greedy": 0.5, "opax": 0.5}}
    assert lb.ranked_block(apart, [*entries, "opax"]) == (["a", "b"], ["random", "sepa"])


def test_an_entry_done_on_most_tasks_keeps_its_place_over_a_task():
    # opax, slow, has finished two tasks of three: the largest block would be 3 tasks x
    # {random, sepa, greedy} (9 cells); opax is on a majority, so the block is 2 x 4 (8)
    means = {t: {"random": 1.0, "sepa": 0.5, "greedy": 0.7, "opax": 0.6} for t in "ab"}
    means["c"] = {"random": 1.0, "sepa": 0.5, "greedy": 0.7, "opax": None}
    entries = ["random", "sepa", "greedy", "opax"]
    assert lb.ranked_block(means, entries) == (["a", "b"], entries)
    # finished on one task of three (just added), it waits and the three tasks are ranked
    means["b"]["opax"] = None
    assert lb.ranked_block(means, entries) == (["a", "b", "c"], entries[:3])


def test_an_entry_missing_on_a_task_is_not_ranked(tmp_path, board):
    import shutil

    shutil.copytree(RUNS, tmp_path / "runs")
    for d in (tmp_path / "runs" / "pendulum" / "runs").glob("greedy_seed*"):
        shutil.rmtree(d)
    cut = lb.leaderboard(load_suite(SUITE, check=False), tmp_path / "runs")
    assert "greedy" not in cut.rank["score"] and "greedy" in cut.results["double_integrator"]
    assert still_to_run(cut, "pendulum").startswith("Still to run: greedy (0 of 3) (")
    # the others' places on the double integrator are among themselves: 1..3
    assert sorted(cut.task_ranks["score"]["double_integrator"].values()) == [1, 2, 3]
    full = board.task_ranks["score"]["double_integrator"]
    kept = sorted((e for e in full if e != "greedy"), key=full.__getitem__)
    assert [cut.task_ranks["score"]["double_integrator"][e] for e in kept] == [1, 2, 3]


def test_an_entry_short_of_its_tasks_seeds_is_not_ranked(tmp_path, board):
    import shutil

    shutil.copytree(RUNS, tmp_path / "runs")
    shutil.rmtree(tmp_path / "runs" / "pendulum" / "runs" / "greedy_seed2")
    cut = lb.leaderboard(load_suite(SUITE, check=False), tmp_path / "runs")
    assert cut.results["pendulum"]["greedy"].seeds == [0, 1]  # in its table, two seeds
    assert "greedy" not in cut.rank["score"]
    assert cut.ranked["score"] == board.ranked["score"]
    # greedy's two finished runs took under a second each: the one seed to go likewise
    assert still_to_run(cut, "pendulum") == (
        "Still to run: greedy (2 of 3, under a minute) (`python -m glx.study bench --suite "
        "suite --tasks pendulum` continues them); under a minute of in-loop time one run at "
        "a time, by the median of each entry's finished runs here.")
    assert still_to_run(cut, "double_integrator") == still_to_run(board, "pendulum") == ""


def test_against_field_counts_tasks_by_hand_and_leaves_the_fields_variants_out():
    from glx.study.suite import Suite, Task

    def result(level):  # six seeds, the score level + 0.01 seed: one entry below another
        res = lb.Result(samples=[1])  # on every seed gives one-sided p = 1/64
        for m in ("one-step", "long-term"):
            res.curves[m] = {s: [level + 0.01 * s] for s in range(6)}
        res.seconds = {s: 1.0 for s in range(6)}
        return res

    names = ["random", "greedy", "sepa", "greedy+closed"]
    suite = Suite("t", tuple(Task(t, (), tuple(range(6))) for t in ("a", "b", "c")),
                  tuple(Entry.parse(n) for n in names), OmegaConf.create({}))
    # sepa below greedy on a and b, above it on c
    levels = {"a": (1.0, 0.5, 0.3, 0.4), "b": (1.0, 0.5, 0.45, 0.4), "c": (1.0, 0.5, 0.6, 0.4)}
    results = {t: {n: result(v) for n, v in zip(names, lv, strict=True)}
               for t, lv in levels.items()}
    board = lb.Board(suite, results, {}, {}, {})
    for score in lb.SCORES:
        board.ranked[score] = ["a", "b", "c"]
        board.task_ranks[score] = {t: lb.ranks({n: board.mean_score(t, n) for n in names})
                                   for t in board.ranked[score]}
        board.rank[score] = {n: 1.0 + i for i, n in enumerate(names)}
    # sepa's mean below greedy's on 2 of 3 tasks, each with p = 1/64 < 0.05; greedy+closed
    # is the field's own variant, random the baseline: neither is asked
    assert lb.against_field(board) == {"sepa": (2, 2, 3)}


def test_the_time_left_is_each_entrys_median_run_times_its_seeds_to_go():
    from glx.study.suite import Suite, Task

    def result(seconds):
        return lb.Result(samples=[1], seconds=dict(enumerate(seconds)))

    suite = Suite("default", (Task("a", (), tuple(range(5))),),
                  tuple(Entry.parse(n) for n in ("random", "sepa", "opax", "imspe")),
                  OmegaConf.create({}))
    # sepa: 3 of 5 seeds, median 1200 s (mean 1600) -> 2 x 1200 = 40 min; opax: 1 of 5,
    # 1 h -> 4 h; imspe: none finished, no estimate; random: all five, not named
    results = {"a": {"random": result([1.0] * 5), "sepa": result([600, 1200, 3000]),
                     "opax": result([3600])}}
    board = lb.Board(suite, results, {}, {}, {})
    assert still_to_run(board, "a") == (
        "Still to run: sepa (3 of 5, about 40 min), opax (1 of 5, about 4.0 h), imspe (0 of "
        "5) (`python -m glx.study bench --tasks a` continues them); at least 4.7 h of "
        "in-loop time one run at a time, by the median of each entry's finished runs here, "
        "1 without one not counted.")
    results["a"]["imspe"] = result([60.0] * 5)  # every entry with a finished run: about
    assert "; about 4.7 h of in-loop" in still_to_run(board, "a")
    assert duration(59.9) == "under a minute" and duration(5399) == "about 90 min"
    assert duration(30, "at least") == "at least a few seconds"


def test_every_entry_is_built_for_its_task_before_any_run(monkeypatch):
    # a rollout of one action leaves Sepa no steering horizon (M = L - 1 = 0); random
    # builds, so the entry is what is named
    with pytest.raises(ValueError, match=r"^tasks.double_integrator: method=sepa: .*M"):
        load_suite(SUITE, ["tasks.double_integrator.overrides=[system=double_integrator,"
                           "rollout_length=1]"], tasks=["double_integrator"])
    # a model that cannot be conditioned: greedy (re-planning by itself) is refused
    from glx.models import ExactGPModel
    from glx.models.base import DynamicsModel

    monkeypatch.setattr(ExactGPModel, "condition", DynamicsModel.condition)
    with pytest.raises(ValueError, match=r"^tasks.double_integrator: method=greedy: method=greedy"):
        load_suite(SUITE, tasks=["double_integrator"])


def test_areas_are_over_the_same_samples_when_a_run_is_shorter(tmp_path):
    import shutil

    shutil.copytree(RUNS, tmp_path / "runs")
    metrics = tmp_path / "runs" / "pendulum" / "runs" / "sepa_seed1" / "metrics.jsonl"
    metrics.write_text("".join(metrics.read_text().splitlines(keepends=True)[:-1]))
    config = metrics.with_name("config.yaml")  # a complete run of one iteration
    config.write_text(config.read_text().replace("n_iter: 2", "n_iter: 1"))
    suite = load_suite(SUITE, check=False)
    task = suite.task("pendulum")
    res = lb.task_results(lb.task_runs(tmp_path / "runs", task, suite.entries))
    # one iteration left for sepa's seed 1: every curve of the task cut to one iteration
    assert {len(c) for r in res.values() for cs in r.curves.values() for c in cs.values()} == {1}
    assert res["random"].samples == [24]
    full = lb.task_results(lb.task_runs(RUNS, task, suite.entries))
    assert res["greedy"].area("one-step")[0] == full["greedy"].curves["one-step"][0][0]


def test_the_holm_floor_is_the_smallest_corrected_p():
    """With every seed on one side, the exact two-sided signed-rank p is 2/2^n (scipy), and
    Holm over m such p's gives m times it: the sentence appears exactly when that is >= ALPHA."""
    from scipy.stats import wilcoxon

    from glx.study.bench import holm_floor

    p = wilcoxon([0.1 * (k + 1) for k in range(10)], method="exact").pvalue
    assert p == pytest.approx(2 / 2 ** 10, rel=1e-12)  # both exact dyadic fractions
    assert min(holm([p] * 105)) == pytest.approx(105 * p, rel=1e-12)
    assert "0.21" in holm_floor(10, 105) and "105 pairs" in holm_floor(10, 105)
    assert holm_floor(20, 105) == ""  # 105 · 2/2^20 = 2e-4: Holm can reject
    assert holm_floor(10, 25) == ""  # 25 · 2/1024 = 0.049 < 0.05
    assert holm_floor(10, 26) != ""


def test_the_prior_levels_are_the_prior_means_errors_over_randoms_by_hand(board):
    kept = json.loads((RUNS / "pendulum" / lb.PRIOR_FILE).read_text())["rmse"]
    for prior in ("x′ = 0", "x′ = x"):
        parts = []
        for measure, family in (("one-step", "onestep_rmse"), ("long-term", "longterm_rmse")):
            finals = [_records("pendulum", "random", s)[-1][family] for s in (0, 1, 2)]
            base = {d: sum(f[d] for f in finals) / len(finals) for d in finals[0]}
            level = sum(kept[prior][family][d] / base[d] for d in base) / len(base)
            # a mean of 3 finals, then of 3 ratios, rounded in another order
            assert board.prior["pendulum"][prior][measure] == pytest.approx(level, rel=1e-14)
            parts.append(level)
        assert board.prior["pendulum"][prior]["score"] == pytest.approx(sum(parts) / 2,
                                                                        rel=1e-14)
    # the three entries' scores are 0.87-0.95 and their reachable scores 0.97-1.33
    # (above): all above persistence's 0.62 on the box, all below its 99.1 on the visited
    assert prior_line(board, "pendulum") == (
        "A model that has learnt nothing (the GP's prior mean as its prediction: x′ = 0, or "
        "x′ = x as with delta targets): score 1.64 (x′ = 0) and 0.62 (x′ = x), 0 of 3 "
        "entries below the better; reachable score 1.88e+03 (x′ = 0) and 99.1 (x′ = x), 3 "
        "of 3 entries below the better.")
    assert [round(board.mean_score("pendulum", e, s), 2) for s in ("score", "reachable")
            for e in ("sepa", "greedy", "sepa+closed")] == [0.95, 0.87, 0.95, 1.32, 0.97, 1.33]


def test_the_board_reads_each_entrys_runs_once(monkeypatch):
    # the prior levels reuse the random runs the curves were divided by
    calls = []

    def counted(runs, method, seeds):
        calls.append(method)
        return complete(runs, method, seeds)

    complete = lb.complete_runs
    monkeypatch.setattr(lb, "complete_runs", counted)
    suite = load_suite(SUITE, check=False)
    built = lb.leaderboard(suite, RUNS)
    assert built.prior and len(calls) == len(suite.tasks) * len(suite.entries)
    assert calls.count(lb.BASELINE) == len(suite.tasks)


def test_a_tasks_prior_is_computed_once_and_again_when_its_settings_change(tmp_path):
    import shutil

    shutil.copytree(RUNS / "double_integrator", tmp_path / "double_integrator")
    path = tmp_path / "double_integrator" / lb.PRIOR_FILE
    committed = json.loads(path.read_text())
    path.unlink()
    task = load_suite(SUITE, check=False).task("double_integrator")
    rnd = lb.task_runs(tmp_path, task, [lb.Entry.parse(lb.BASELINE)])[lb.BASELINE]
    levels = lb.task_prior(tmp_path, task, rnd)
    written = json.loads(path.read_text())
    assert written["settings"] == committed["settings"]
    # the committed file may come from another CPU, whose float64 roundings of the same
    # short rollouts differ by some ulps: 1e-9 is that with a wide margin
    for prior, families in committed["rmse"].items():
        for family, dims in families.items():
            assert written["rmse"][prior][family] == pytest.approx(dims, rel=1e-9)
    # read back where the settings are the same: a changed number shows it was read ...
    written["rmse"]["x′ = 0"]["onestep_rmse"] = {d: 1e9 for d in
                                                 written["rmse"]["x′ = 0"]["onestep_rmse"]}
    path.write_text(json.dumps(written))
    assert lb.task_prior(tmp_path, task, rnd)["x′ = 0"]["one-step"] > 1e6
    # ... and computed again where they differ
    written["settings"]["evaluation"]["n_onestep"] += 1
    path.write_text(json.dumps(written))
    again = lb.task_prior(tmp_path, task, rnd)
    assert all(again[p] == levels[p] for p in levels)  # the same CPU: the same numbers


def test_the_tasks_where_a_score_sees_no_learning_are_named(board):
    # pendulum's box score: 0 of 3 entries below persistence's 0.62 (the sentence above);
    # the double integrator's: every entry below both priors, as on its visited states
    assert blind_tasks(board) == (
        "At most 20% of the entries beat a model that has learnt nothing (the better of the "
        "GP's two prior means as the prediction) by the box's score on pendulum (0 of 3): "
        "there the ranks order how far each model falls short of it.")
    assert "on pendulum (0 of 3)" in blind_tasks(board, share=0.0)
    assert "double_integrator" in blind_tasks(board, share=1.0)  # 3 of 3 <= 100 %
    unscored = lb.Board(board.suite, board.results, board.rank, board.task_ranks, board.ranked)
    assert blind_tasks(unscored) == ""  # no prior levels: nothing to say


def test_the_curves_draw_the_better_prior_in_every_panel(board, tmp_path, monkeypatch):
    import matplotlib.axes
    import matplotlib.figure

    from glx.study.bench import curves_figure

    drawn, axhline = [], matplotlib.axes.Axes.axhline

    def spy(self, y=0, *args, **kwargs):
        if kwargs.get("label") == "learnt nothing":
            drawn.append(y)
        return axhline(self, y, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "axhline", spy)
    saved, savefig = [], matplotlib.figure.Figure.savefig

    def keep(self, *args, **kwargs):
        saved.append(self)
        return savefig(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    curves_figure(board, "pendulum", tmp_path)
    # every panel's y labels plain numbers (none of matplotlib's 9×10⁻¹), and some shown
    for ax in saved[0].axes:
        major = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
        assert major and all(float(t) > 0 for t in major), major
        assert not any(t.get_text() for t in ax.get_yticklabels(minor=True))
    # one panel per measure, in MEASURES' order, each at the lower of the two priors
    levels = board.prior["pendulum"]
    assert drawn == [min(v[m] for v in levels.values()) for m in lb.MEASURES]
