"""The docs' code runs as written: the model example of docs/extending.md and the
load_run example of docs/usage.md (the README's Python block: tests/test_api.py)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import torch
from conftest import ROLLOUT
from omegaconf import OmegaConf, open_dict

from glx.models import DynamicsModel
from glx.run import run

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _python_blocks(page: str, section: str) -> list[str]:
    """The ``python`` code blocks of section ``section`` (a heading) of ``docs/<page>``."""
    text = (DOCS / page).read_text()
    body = text.split(f"# {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


@pytest.fixture
def linear_module(tmp_path, monkeypatch):
    (block,) = _python_blocks("extending.md", "Extending glx")
    (tmp_path / "readme_models.py").write_text(block)
    monkeypatch.syspath_prepend(str(tmp_path))
    import readme_models
    yield readme_models
    sys.modules.pop("readme_models", None)


def test_the_model_example_runs_in_the_loop_and_reloads(linear_module, small_cfg, tmp_path):
    cfg = small_cfg("method=iglob", "n_iter=1")
    with open_dict(cfg):
        cfg.model = OmegaConf.create({"_target_": "readme_models.LinearModel", "ridge": 1e-6})
    records = run(cfg, output_dir=tmp_path / "run")
    assert len(records) == 1 and records[0].n_samples == 2 * ROLLOUT
    loaded = DynamicsModel.load(tmp_path / "run" / "model.pt")
    assert type(loaded).__name__ == "LinearModel" and loaded.n_train == 2 * ROLLOUT
    f, u = torch.randn(4, 5, dtype=torch.float64), torch.randn(4, 1, dtype=torch.float64)
    import glx
    _, model, _ = glx.load_run(tmp_path / "run")
    for a, b in zip(loaded.predict(f, u), model.predict(f, u), strict=True):
        assert torch.equal(a, b)
    # the least-squares fit is exact on data from a linear map
    w = torch.randn(7, 5, dtype=torch.float64)
    z = torch.cat([f, u, torch.ones(4, 1, dtype=torch.float64)], -1)
    fresh = linear_module.LinearModel(ridge=0.0, input_low=[-1] * 6, input_high=[1] * 6, d_f=5)
    big_f, big_u = torch.randn(50, 5, dtype=torch.float64), torch.randn(50, 1, dtype=torch.float64)
    big_z = torch.cat([big_f, big_u, torch.ones(50, 1, dtype=torch.float64)], -1)
    fresh.fit(big_f, big_u, big_z @ w)
    torch.testing.assert_close(fresh.predict(f, u)[0], z @ w)


def test_dynamics_model_load_refuses_a_foreign_file(tmp_path):
    torch.save({"kind": "something"}, tmp_path / "x.pt")
    with pytest.raises(ValueError, match="not a glx model file"):
        DynamicsModel.load(tmp_path / "x.pt")
    torch.save({"_target_": "torch.nn.Linear"}, tmp_path / "y.pt")
    with pytest.raises(ValueError, match="is not a DynamicsModel class"):
        DynamicsModel.load(tmp_path / "y.pt")


def test_the_load_run_example(small_cfg, tmp_path):
    (block,) = _python_blocks("usage.md", "Outputs")
    run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    scope: dict = {}
    exec(block.replace("outputs/runs/<time>_iglob_cartpole_seed0", str(tmp_path)), scope)
    assert scope["mean"].shape == scope["var"].shape == (1, 5)
    assert bool((scope["var"] > 0).all())
