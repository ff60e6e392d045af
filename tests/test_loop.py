"""The loop does what Algorithms 1 and 2 say, checked from the run's own outputs.

Each check recomputes a recorded number independently from ``data.npz``: a loop that
evaluated before refitting, or counted only the latest rollout's states, fails here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from conftest import read_metrics

from glx.build import build
from glx.outputs import MACHINE_KEYS
from glx.run import run

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)


def _load(out):
    with np.load(out / "data.npz") as npz:
        return {k: torch.from_numpy(npz[k]) for k in npz.files}


@pytest.fixture(scope="module")
def random_run(tmp_path_factory):
    from conftest import compose_cfg
    cfg = compose_cfg(["method=random", "n_iter=3"])
    out = tmp_path_factory.mktemp("loop")
    return cfg, out, run(cfg, output_dir=out)


def test_iteration_i_scores_the_model_refit_on_d_init_plus_i_rollouts(random_run):
    cfg, out, records = random_run
    system, model, _, evaluator = build(cfg)
    data = _load(out)
    f, f_next = system.features(data["x"]), system.features(data["x_next"])
    for i in range(0, len(records) + 1):  # the same chain of fits as the run
        keep = data["iteration"] <= i
        model.fit(f[keep], data["u"][keep], f_next[keep])
        if i >= 1:
            one_rmse, _ = evaluator.onestep(model)
            long_rmse, _ = evaluator.longterm(model)
            assert records[i - 1].onestep_rmse == one_rmse, i
            assert records[i - 1].longterm_rmse == long_rmse, i
            assert records[i - 1].n_samples == int(keep.sum())


def test_exploration_ratio_counts_every_state_visited_so_far(random_run):
    cfg, out, records = random_run
    system, _, _, evaluator = build(cfg)
    data = _load(out)
    for i, record in enumerate(records, start=1):
        keep = data["iteration"] <= i
        visited = torch.cat([data["x"][keep][:1], data["x_next"][keep]])
        assert record.exploration_ratio == evaluator.exploration(visited)
        latest = data["iteration"] == i
        only_latest = evaluator.exploration(torch.cat([data["x"][latest][:1],
                                                       data["x_next"][latest]]))
        if i > 1:  # the test can tell the two apart
            assert only_latest < record.exploration_ratio
    ratios = [r.exploration_ratio for r in records]
    assert ratios == sorted(ratios)


def test_the_entropy_sum_is_taken_under_the_model_that_planned(random_run):
    cfg, out, records = random_run
    system, model, _, _ = build(cfg)
    data = _load(out)
    f, f_next = system.features(data["x"]), system.features(data["x_next"])
    for i, record in enumerate(records, start=1):
        before = data["iteration"] < i
        model.fit(f[before], data["u"][before], f_next[before])
        now = data["iteration"] == i
        states = torch.cat([f[now][:1], f_next[now]])
        from glx.evaluation import entropy_sum
        assert record.entropy_sum == entropy_sum(model, states, data["u"][now])


@pytest.mark.parametrize("method", ["random", "iglob"])
def test_same_config_and_seed_give_identical_metrics(small_cfg, tmp_path, method):
    def strip(path):
        out = []
        for r in read_metrics(path):
            r = {k: v for k, v in r.items() if k not in MACHINE_KEYS}
            r["plan"] = {k: v for k, v in r.get("plan", {}).items() if not k.endswith("/time")}
            out.append(json.dumps(r, sort_keys=True))
        return out

    for name in ("a", "b"):
        run(small_cfg(f"method={method}"), output_dir=tmp_path / name)
    assert strip(tmp_path / "a" / "metrics.jsonl") == strip(tmp_path / "b" / "metrics.jsonl")
    a, b = _load(tmp_path / "a"), _load(tmp_path / "b")
    assert all(torch.equal(a[k], b[k]) for k in a)
