"""The sweep report, the notebook on top of it, and sweeps through real launchers."""

from __future__ import annotations

import csv
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from conftest import SHRINK, read_metrics
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError
from omegaconf import OmegaConf

from glx.report import load_sweep
from glx.report.__main__ import main as report_main
from glx.run import run

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "notebooks" / "reproduce_figures.ipynb"
ENV = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}


def _sweep(*overrides: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m glx -m`` with the tests' shrunk settings."""
    return subprocess.run([sys.executable, "-m", "glx", "-m", *SHRINK, *overrides], cwd=cwd,
                          env=ENV, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A real multirun: method.M x method.T x seed; two of the four (M, T) pairs do not
    add up to the rollout length, so their four jobs fail."""
    root = tmp_path_factory.mktemp("sweep")
    proc = _sweep("method=iglob", "seed=0,1", "method.M=9,8", "method.T=3,4",
                f"hydra.sweep.dir={root}", cwd=root)
    assert proc.returncode != 0  # Hydra reports the failed jobs after the others ran
    return root


def test_report_groups_by_the_settings_that_differ_and_lists_failures(sweep, tmp_path):
    report_main([str(sweep), "--out", str(tmp_path), "--mark", "1:a marked iteration"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    groups = summary["cartpole"]
    assert set(groups) == {"iglob (method.M=8, method.T=4)", "iglob (method.M=9, method.T=3)"}
    for g in groups.values():
        assert g["seeds"] == 2 and g["iteration"] == 2  # an int, not a mean/std pair
        # the group's mean is the mean over its runs' final records
        finals = [read_metrics(sweep / r / "metrics.jsonl")[-1]["onestep_rmse"]["thetadot"]
                  for r in g["runs"]]
        assert g["final"]["onestep_rmse/thetadot"]["mean"] == pytest.approx(
            statistics.fmean(finals))
        assert g["final"]["onestep_rmse/thetadot"]["std"] == pytest.approx(
            statistics.stdev(finals))
    failed = summary["jobs"]["failed"]
    assert len(failed) == 4 and all("glx: error" in f["message"] for f in failed)
    assert all("do not add up" in f["message"] for f in failed)
    text = (tmp_path / "report.md").read_text()
    assert "4 complete, 0 incomplete, 4 failed" in text
    assert "Iteration 1 is marked in the figures: a marked iteration" in text
    assert "## Time per run" in text and "iglob (method.M=8, method.T=4)" in text
    with (tmp_path / "final.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["metric"] for r in rows} >= {"onestep_rmse", "longterm_mape", "exploration_ratio"}
    dims = [r["dimension"] for r in rows if r["metric"] == "onestep_rmse"][:5]
    assert dims == ["y", "ydot", "sin_theta", "cos_theta", "thetadot"]  # state order
    for name in ("onestep_rmse", "onestep_mape", "longterm_rmse", "longterm_mape",
                 "exploration_ratio", "entropy_sum"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


def test_report_never_averages_runs_of_different_length_or_incomplete_runs(small_cfg,
                                                                          tmp_path):
    runs = tmp_path / "runs"
    for n_iter in (1, 2):
        run(small_cfg("method=random", f"n_iter={n_iter}"), output_dir=runs / f"n{n_iter}")
    run(small_cfg("method=random", "n_iter=2", "seed=1"), output_dir=runs / "cut")
    metrics = runs / "cut" / "metrics.jsonl"
    metrics.write_text(metrics.read_text().splitlines(keepends=True)[0])  # stopped after 1
    sweep = load_sweep(runs)
    labels = sorted(g.label for g in sweep.groups["cartpole"])
    assert labels == ["random (n_iter=1)", "random (n_iter=2)"]
    assert all(len(g.runs) == 1 for g in sweep.groups["cartpole"])
    (cut,) = sweep.jobs("incomplete")
    assert cut.path.name == "cut" and "1 of 2 iterations" in cut.message


def test_report_refuses_a_dir_without_runs(tmp_path, capsys):
    with pytest.raises(SystemExit):
        report_main([str(tmp_path)])
    assert "no runs" in capsys.readouterr().err


def _run_notebook(sweep_dir: Path, out: Path) -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    (param,) = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    param.source = f"SWEEP = {str(sweep_dir)!r}\nFIGURES = {str(out)!r}"
    NotebookClient(nb, timeout=240, kernel_name="python3",
                   resources={"metadata": {"path": str(out)}}).execute()


def test_notebook_shows_the_reports_figures_and_fails_loudly_without_runs(sweep, tmp_path):
    _run_notebook(sweep, tmp_path)
    assert (tmp_path / "onestep_rmse.png").is_file() and (tmp_path / "report.md").is_file()
    with pytest.raises(CellExecutionError, match="no complete glx runs"):
        _run_notebook(tmp_path / "empty", tmp_path)


def test_a_sweep_runs_through_submitit_local(tmp_path):
    proc = _sweep("hydra/launcher=submitit_local", "method=random", "seed=0,1",
                f"hydra.sweep.dir={tmp_path}", "hydra.launcher.timeout_min=5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    dirs = sorted(p.parent for p in tmp_path.rglob("metrics.jsonl"))
    assert len(dirs) == 2
    seeds = set()
    for d in dirs:
        records = read_metrics(d / "metrics.jsonl")
        assert [r["iteration"] for r in records] == [1, 2]
        seeds.add(OmegaConf.load(d / "config.yaml").seed)
    assert seeds == {0, 1}


def test_the_slurm_preset_composes():
    proc = subprocess.run([sys.executable, "-m", "glx", "hydra/launcher=slurm",
                           "hydra.launcher.partition=cpu", "--cfg", "hydra", "-p",
                           "hydra.launcher"], env=ENV, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "SlurmLauncher" in text and "partition: cpu" in text
    for option in ("cpus_per_task: 1", "array_parallelism:", "timeout_min:", "mem_gb:",
                   "OMP_NUM_THREADS=1"):
        assert option in text


def test_times_csv_has_every_timed_column_a_group_has(small_cfg, tmp_path):
    """A group whose records lack a run's wall time (older runs) leaves its cells empty
    instead of dropping the column for every group, or failing, by which group is first."""
    runs = tmp_path / "runs"
    for n_iter in (1, 2):
        run(small_cfg("method=random", f"n_iter={n_iter}"), output_dir=runs / f"n{n_iter}")
    metrics = runs / "n1" / "metrics.jsonl"
    old = [{**json.loads(line), "wall_s": None} for line in metrics.read_text().splitlines()]
    metrics.write_text("".join(json.dumps(r) + "\n" for r in old))
    report_main([str(runs), "--out", str(tmp_path / "report")])
    with (tmp_path / "report" / "times.csv").open() as fh:
        rows = {r["group"]: r for r in csv.DictReader(fh)}
    assert rows["random (n_iter=1)"]["run_s_mean"] == ""
    assert float(rows["random (n_iter=2)"]["run_s_mean"]) > 0


def test_a_setting_that_is_the_runs_own_seed_does_not_split_a_group(small_cfg, tmp_path):
    # imspe draws its reference set per run seed (reference_seed: ${seed}): the resolved
    # configs differ in it exactly as in the seed, which a group averages over
    for seed in (0, 1):
        run(small_cfg("method=imspe", "n_iter=1", f"seed={seed}"),
            output_dir=tmp_path / f"imspe_seed{seed}")
    (group,) = load_sweep(tmp_path).groups["cartpole"]
    assert group.label == "imspe" and sorted(r.seed for r in group.runs) == [0, 1]


def test_a_setting_glx_gained_later_splits_no_group_at_its_default(small_cfg, tmp_path):
    # seed 0 stands for a run from before glx had planner.ms_dtol and
    # evaluation.reachable_n (its config lacks them); seed 1 holds both at glx's default
    import shutil

    from glx.report.sweep import later_settings

    for seed in (0, 1):
        run(small_cfg("method=random", "n_iter=1", f"seed={seed}"),
            output_dir=tmp_path / f"random_seed{seed}")
    # a method's own setting that another method has not (random has no method.Q) is no
    # later setting
    run(small_cfg("method=sepa", "n_iter=1"), output_dir=tmp_path / "sepa_seed0")
    both = load_sweep(tmp_path)
    assert both.later["cartpole"] == later_settings([r for g in both.groups["cartpole"]
                                                     for r in g.runs]) == {}
    shutil.rmtree(tmp_path / "sepa_seed0")
    older = tmp_path / "random_seed0" / "config.yaml"
    tree = OmegaConf.load(older)
    del tree.planner["ms_dtol"], tree.evaluation["reachable_n"]
    OmegaConf.save(tree, older)
    sweep = load_sweep(tmp_path)
    (group,) = sweep.groups["cartpole"]
    assert group.label == "random" and len(group.runs) == 2
    assert later_settings(group.runs) == sweep.later["cartpole"] == {
        "evaluation.reachable_n": 1000, "planner.ms_dtol": 1e-08}
    report_main([str(tmp_path), "--out", str(tmp_path / "report")])
    assert ("so they name no group: `evaluation.reachable_n` = 1000, `planner.ms_dtol` = 1e-08."
            in (tmp_path / "report" / "report.md").read_text())
    # a third run off the default: ms_dtol now tells the runs apart (the older one as
    # None); reachable_n, at its default wherever it is set, still does not
    shutil.copytree(tmp_path / "random_seed1", tmp_path / "random_seed2")
    third = tmp_path / "random_seed2" / "config.yaml"
    tree = OmegaConf.load(third)
    tree.seed, tree.planner.ms_dtol = 2, 1e-6
    OmegaConf.save(tree, third)
    labels = sorted(g.label for g in load_sweep(tmp_path).groups["cartpole"])
    assert labels == ["random (planner.ms_dtol=1e-06)", "random (planner.ms_dtol=1e-08)",
                      "random (planner.ms_dtol=None)"]
    # with the run at the default gone, the one value set is off the default: it splits
    shutil.rmtree(tmp_path / "random_seed1")
    labels = sorted(g.label for g in load_sweep(tmp_path).groups["cartpole"])
    assert labels == ["random (planner.ms_dtol=1e-06)", "random (planner.ms_dtol=None)"]
