"""The loop end to end on shrunk configs: outputs, finiteness, sharing, resume."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import ROLLOUT as L
from conftest import read_metrics

import glx
from glx.build import build
from glx.models import DynamicsModel
from glx.outputs import RunDir
from glx.provenance import this_launch
from glx.run import run
from glx.runlog import flatten

KEYS = {"iteration", "n_samples", "onestep_rmse", "onestep_mape", "longterm_rmse",
        "longterm_mape", "exploration_ratio", "entropy_sum", "time", "wall_s", "peak_rss_mb"}


def _finite(record) -> bool:
    return all(math.isfinite(v) for v in flatten(record).values())


@pytest.mark.parametrize("method", ["random", "iglob"])
def test_run_writes_every_output(small_cfg, tmp_path, method):
    cfg = small_cfg(f"method={method}")
    records = run(cfg, output_dir=tmp_path)
    assert [r.iteration for r in records] == [1, 2]
    lines = read_metrics(tmp_path / "metrics.jsonl")
    assert lines == json.loads(json.dumps([r.to_json() for r in records]))
    for r in lines:
        assert KEYS <= set(r) and _finite(r)
        assert set(r["time"]) == {"fit", "plan", "execute", "evaluate"}
        assert set(r["onestep_rmse"]) == {"y", "ydot", "sin_theta", "cos_theta", "thetadot"}
    assert [r["n_samples"] for r in lines] == [2 * L, 3 * L]
    data = np.load(tmp_path / "data.npz")
    assert data["x"].shape == (3 * L, 4) and data["u"].shape == (3 * L, 1)
    assert np.bincount(data["iteration"]).tolist() == [L, L, L]
    # consecutive transitions of one rollout chain up; every rollout starts at x0
    assert np.allclose(data["x"][1:L], data["x_next"][:L - 1])
    assert np.allclose(data["x"][[0, L, 2 * L]], 0.0)
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
    model = DynamicsModel.load(tmp_path / "model.pt")
    assert model.n_train == 3 * L
    # paths.npz: one row per iteration, the executed path being data.npz's rollout
    paths = np.load(tmp_path / "paths.npz")
    assert paths["iteration"].tolist() == [1, 2]
    assert paths["executed"].shape == (2, L + 1, 4) == paths["predicted"].shape
    for row, it in enumerate((1, 2)):
        xs = data["x"][data["iteration"] == it]
        assert np.allclose(paths["executed"][row, :L], xs)  # cart-pole: box = state
        assert np.allclose(paths["predicted"][row, 0], xs[0])  # the model's rollout from x0
    if method == "iglob":
        plan = lines[-1]["plan"]
        assert {"target", "target_on_boundary", "target_closest_distance",
                "entropy_planned", "steer/fval", "trajectory/iterations"} <= set(plan)
        assert np.allclose(paths["target"][-1], list(plan["target"].values()))
        assert (paths["segment_start"] >= 0).all() and np.isfinite(paths["planned"]).any()
    else:
        assert np.isnan(paths["target"]).all() and (paths["segment_start"] == -1).all()


def test_initial_data_are_shared_across_methods(small_cfg, tmp_path):
    for method in ("random", "info"):
        run(small_cfg(f"method={method}", "n_iter=1"), output_dir=tmp_path / method)
    a, b = (np.load(tmp_path / m / "data.npz") for m in ("random", "info"))
    init = a["iteration"] == 0
    assert np.array_equal(a["x"][init], b["x"][init])
    assert np.array_equal(a["u"][init], b["u"][init])
    assert not np.array_equal(a["u"][~init], b["u"][~init])


@pytest.mark.parametrize("eval_initial", [False, True])
def test_resume_continues_where_it_stopped(small_cfg, tmp_path, eval_initial):
    opt = f"eval_initial={eval_initial}"
    full = run(small_cfg("method=random", "n_iter=3", opt), output_dir=tmp_path / "full")
    run(small_cfg("method=random", "n_iter=2", opt), output_dir=tmp_path / "part")
    resumed = run(small_cfg("method=random", "n_iter=3", "resume=true", opt),
                  output_dir=tmp_path / "part")
    expected = [0, 1, 2, 3] if eval_initial else [1, 2, 3]
    assert [r.iteration for r in resumed] == expected
    assert [r["iteration"] for r in read_metrics(tmp_path / "part" / "metrics.jsonl")] == expected
    for key in ("onestep_rmse", "exploration_ratio"):
        assert getattr(resumed[-1], key) == pytest.approx(getattr(full[-1], key), rel=1e-6)
    # run.json keeps what made each launch: the first from scratch, the second after 2
    launches = RunDir(tmp_path / "part").description().launches
    assert [launch["after_iteration"] for launch in launches] == [0, 2]
    assert launches[0].keys() == this_launch().keys() and launches[1]["torch"] == torch.__version__


def test_a_launch_names_the_commit_it_ran():
    head = subprocess.run(["git", "-C", str(Path(glx.__file__).parents[1]), "rev-parse",
                           "--short=12", "HEAD"], capture_output=True, text=True)
    if head.returncode:
        pytest.skip("glx runs from no git checkout")
    commit = this_launch()["commit"]
    assert commit.rstrip("+") == head.stdout.strip() and len(commit) in (12, 13)
    assert this_launch(4)["after_iteration"] == 4 and this_launch()["cpu"]


def test_seed_reproduces_a_run(small_cfg, tmp_path):
    a = run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path / "a")
    b = run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path / "b")
    c = run(small_cfg("method=random", "n_iter=1", "seed=1"), output_dir=tmp_path / "c")
    assert a[0].onestep_rmse == b[0].onestep_rmse != c[0].onestep_rmse


def test_command_line_entry_point(tmp_path):
    from conftest import SHRINK
    env = {**os.environ, "MUJOCO_GL": "disable"}
    proc = subprocess.run(
        [sys.executable, "-m", "glx", f"hydra.run.dir={tmp_path}", "method=random",
         *[o for o in SHRINK if not o.startswith("n_iter")], "n_iter=1"],
        capture_output=True, text=True, env=env, timeout=300,
        cwd=tmp_path)  # configs come from the installed package, not the cwd
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(read_metrics(tmp_path / "metrics.jsonl")) == 1
    assert (tmp_path / ".hydra" / "config.yaml").exists()


def test_load_run_gives_back_the_system_model_and_config(small_cfg, tmp_path):
    import glx
    from glx.systems import CartPole
    run(small_cfg("method=sepa", "n_iter=1"), output_dir=tmp_path)
    system, model, cfg = glx.load_run(tmp_path)
    assert isinstance(system, CartPole) and cfg.method._target_ == "glx.methods.Sepa"
    data = np.load(tmp_path / "data.npz")
    assert model.n_train == len(data["u"]) == 2 * L
    # the loaded model is the one the run scored: its one-step RMSE is reproduced
    _, _, _, evaluator = build(cfg)
    assert evaluator.onestep(model)[0] == read_metrics(tmp_path / "metrics.jsonl")[-1][
        "onestep_rmse"]
    with pytest.raises(FileNotFoundError, match="not a finished glx run dir"):
        glx.load_run(tmp_path / "nope")


def test_build_passes_runtime_sizes(small_cfg):
    system, model, method, evaluator = build(small_cfg("model.drop_invariant=true"))
    assert model.ignored_inputs == (0,)
    assert torch.equal(model.input_low[-1:], system.u_min)


def test_target_distance_ignores_dimensions_the_model_ignores(small_cfg, tmp_path):
    records = run(small_cfg("method=sepa", "n_iter=1", "model.drop_invariant=true"),
                  output_dir=tmp_path)
    plan = records[0].plan
    data = np.load(tmp_path / "data.npz")
    states = torch.from_numpy(np.concatenate([data["x"][L:L + 1], data["x_next"][L:]]))
    from glx.systems import CartPole
    sys_ = CartPole()
    target = sys_.from_box(torch.tensor([plan["target"][n] for n in sys_.box_names]))
    lo, hi = sys_.feature_bounds()
    diff = (sys_.features(states) - sys_.features(target)) / ((hi - lo) / 2)
    expected = diff[:, 1:].norm(dim=-1).min()  # y (index 0) left out
    assert plan["target_closest_distance"] == pytest.approx(float(expected))


def test_entropy_sum_is_eq26_under_the_model_that_planned(small_cfg, tmp_path):
    """Iteration 1's entropy sum: eq. 26 along the executed rollout, D_init's model."""
    from glx.models import gaussian_entropy
    from glx.systems import CartPole
    cfg = small_cfg("method=random", "n_iter=1")
    records = run(cfg, output_dir=tmp_path)
    _, model, _, _ = build(cfg)
    data = {k: torch.from_numpy(v) for k, v in np.load(tmp_path / "data.npz").items()}
    sys_ = CartPole()
    init, new = data["iteration"] == 0, data["iteration"] == 1
    model.fit(sys_.features(data["x"][init]), data["u"][init],
              sys_.features(data["x_next"][init]))
    _, var = model.predict(sys_.features(data["x"][new]), data["u"][new])
    expected = float(gaussian_entropy(var).sum())
    assert records[0].entropy_sum == pytest.approx(expected, rel=1e-9)
    model.fit(sys_.features(data["x"]), data["u"], sys_.features(data["x_next"]))
    _, var_after = model.predict(sys_.features(data["x"][new]), data["u"][new])
    assert float(gaussian_entropy(var_after).sum()) < expected - 1.0  # refit model differs


def test_a_method_returning_the_wrong_number_of_actions_is_stopped(small_cfg, tmp_path,
                                                                   monkeypatch):
    from glx.methods import Random
    from glx.methods.base import Proposal
    monkeypatch.setattr(Random, "propose", lambda self, model, system, gen: Proposal(
        actions=torch.zeros(3, 1, dtype=torch.float64)))
    with pytest.raises(RuntimeError, match=f"expected \\({L}, 1\\)"):
        run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    assert (tmp_path / "config.yaml").exists() and not (tmp_path / "metrics.jsonl").exists()
    assert np.load(tmp_path / "data.npz")["x"].shape == (L, 4)  # D_init is kept
