"""Reliability: resume that checks, atomic files, interrupts, injected faults survived."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import ROLLOUT as L
from conftest import SHRINK, compose_cfg, read_metrics

from glx.errors import RunInterrupted, UsageError
from glx.outputs import DATA, MACHINE_KEYS, RunDir, load_checkpoint
from glx.run import run

ENV = {**os.environ, "MUJOCO_GL": "disable"}


def _without_times(records: list[dict]) -> list[dict]:
    out = []
    for r in records:
        r = {k: v for k, v in r.items() if k not in MACHINE_KEYS}
        if "plan" in r:
            r["plan"] = {k: v for k, v in r["plan"].items() if not k.endswith("/time")}
        out.append(r)
    return out


def _glx(args: list[str], cwd: Path, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "glx", *args], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


# ------------------------------------------------------------------ resume
@pytest.fixture
def finished_random_run(small_cfg, tmp_path):
    out = tmp_path / "run"
    run(small_cfg("method=random", "n_iter=1"), output_dir=out)
    return out


def _snapshot(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}


@pytest.mark.parametrize("overrides, match", [
    (["method=iglob"], "method: glx.methods.Random -> glx.methods.IGlob"),
    (["system=reacher3", "method=random"], "system: glx.systems.CartPole -> "
                                           "glx.systems.MjcfSystem"),
    (["method=random", "seed=3"], "seed: 0 -> 3"),
    (["method=random", "evaluation.n_onestep=10"], "evaluation.n_onestep: 64 -> 10"),
])
def test_resume_refuses_a_different_run_before_any_work(finished_random_run, overrides,
                                                        match):
    before = _snapshot(finished_random_run)
    cfg = compose_cfg([*overrides, "n_iter=2", "resume=true"])
    with pytest.raises(UsageError, match=match):
        run(cfg, output_dir=finished_random_run)
    assert _snapshot(finished_random_run) == before  # nothing was touched


def test_resume_true_needs_a_checkpoint(tmp_path):
    with pytest.raises(UsageError, match=f"{tmp_path / 'empty'} holds no checkpoint.pt"):
        run(compose_cfg(["method=random", "resume=true"]), output_dir=tmp_path / "empty")
    assert not (tmp_path / "empty").exists()
    with pytest.raises(UsageError, match="resume must be true, false or auto, got 'maybe'"):
        run(compose_cfg(["method=random", "resume=maybe"]), output_dir=tmp_path / "x")


def test_resume_auto_resumes_or_starts(small_cfg, tmp_path):
    fresh = run(small_cfg("method=random", "n_iter=1", "resume=auto"), output_dir=tmp_path)
    assert [r.iteration for r in fresh] == [1]
    more = run(small_cfg("method=random", "n_iter=2", "resume=auto"), output_dir=tmp_path)
    assert [r.iteration for r in more] == [1, 2]
    assert more[0] == fresh[0]


def test_a_corrupt_checkpoint_is_refused_and_kept(finished_random_run):
    ckpt = finished_random_run / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:100])  # truncated
    before = _snapshot(finished_random_run)
    for mode in ("true", "auto"):
        with pytest.raises(UsageError, match="checkpoint.pt cannot be read"):
            run(compose_cfg(["method=random", "n_iter=2", f"resume={mode}"]),
                output_dir=finished_random_run)
    assert _snapshot(finished_random_run) == before


def test_command_line_refusals_are_one_line_and_leave_no_run_dir(finished_random_run,
                                                                 tmp_path):
    hydra_files = {p.name: p.read_bytes() for p in (finished_random_run / ".hydra").glob("*")} \
        if (finished_random_run / ".hydra").exists() else {}
    cases = [
        ([f"hydra.run.dir={finished_random_run}", "method=iglob", "resume=true"],
         "method: glx.methods.Random -> glx.methods.IGlob"),
        ([f"hydra.run.dir={finished_random_run}", "system=reacher2", "method=random",
          "resume=true"], "system: glx.systems.CartPole -> glx.systems.Reacher2"),
        ([f"hydra.run.dir={tmp_path / 'none'}", "resume=true"], "holds no checkpoint.pt"),
        ([f"hydra.run.dir={tmp_path / 'bad'}", "n_iter=0"], "n_iter must be a positive"),
        ([f"hydra.run.dir={tmp_path / 'mjcf'}", "system=mjcf"], "system.xml_path has no value"),
    ]
    procs = [(_glx(args, cwd=tmp_path), match) for args, match in cases]
    for proc, match in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 2, err
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("glx: error: ") and match in lines[0]
    for name in ("none", "bad", "mjcf"):
        assert not (tmp_path / name).exists()
    assert {p.name: p.read_bytes() for p in (finished_random_run / ".hydra").glob("*")} \
        == hydra_files


def test_a_resumed_launch_keeps_the_original_hydra_files(tmp_path):
    out = tmp_path / "run"
    base = [f"hydra.run.dir={out}", "method=random", *SHRINK]
    first = _glx([*[o for o in base if not o.startswith("n_iter")], "n_iter=1"], cwd=tmp_path)
    assert first.wait(timeout=300) == 0
    original = {p.name: p.read_bytes() for p in (out / ".hydra").iterdir()}
    second = _glx([*[o for o in base if not o.startswith("n_iter")], "n_iter=2",
                   "resume=true"], cwd=tmp_path)
    assert second.wait(timeout=300) == 0, second.stderr.read()
    assert {p.name: p.read_bytes() for p in (out / ".hydra").iterdir()} == original
    assert [r["iteration"] for r in read_metrics(out / "metrics.jsonl")] == [1, 2]


# ------------------------------------------------------------- interrupts
_KILL_DURING_CHECKPOINT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import torch
    sys.path.insert(0, {tests!r})
    from conftest import compose_cfg
    from glx.run import run

    marker, calls, save = Path({marker!r}), [0], torch.save

    def slow_save(obj, fh):
        calls[0] += getattr(fh, "name", "").endswith(".checkpoint.pt.tmp")
        if calls[0] == 2:  # the second checkpoint: write half of it, then hang
            fh.write(b"half a checkpoint")
            fh.flush()
            marker.write_text("writing")
            time.sleep(600)
        save(obj, fh)

    torch.save = slow_save  # glx.outputs.save_checkpoint calls torch.save
    run(compose_cfg({overrides!r}), output_dir={out!r})
""")


def test_sigkill_during_a_checkpoint_write_then_resume_matches(tmp_path):
    overrides = ["method=iglob", "n_iter=3"]
    full = run(compose_cfg(overrides), output_dir=tmp_path / "full")
    out, marker = tmp_path / "killed", tmp_path / "marker"
    script = _KILL_DURING_CHECKPOINT.format(tests=str(Path(__file__).parent), marker=str(marker),
                                            overrides=overrides, out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script], env=ENV)
    deadline = time.monotonic() + 240
    while not marker.exists():
        assert proc.poll() is None and time.monotonic() < deadline, "never reached the write"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert (out / ".checkpoint.pt.tmp").read_bytes() == b"half a checkpoint"
    resumed = run(compose_cfg([*overrides, "resume=true"]), output_dir=out)
    assert [r.iteration for r in resumed] == [1, 2, 3]
    assert _without_times(read_metrics(out / "metrics.jsonl")) == _without_times(
        json.loads(json.dumps([r.to_json() for r in full])))
    a, b = np.load(out / "data.npz"), np.load(tmp_path / "full" / "data.npz")
    assert all(np.array_equal(a[k], b[k]) for k in a.files)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_saves_prints_the_resume_command_and_exits(tmp_path, signum):
    out = tmp_path / "run"
    args = [f"hydra.run.dir={out}", "method=random",
            *[o for o in SHRINK if not o.startswith(("n_iter", "model.fit_maxiter"))],
            "n_iter=30", "model.fit_maxiter=500"]
    proc = _glx(args, cwd=tmp_path)
    deadline = time.monotonic() + 240
    while not (out / "metrics.jsonl").exists() or not read_metrics(out / "metrics.jsonl"):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err[-3000:]
    assert "Traceback" not in err
    (line,) = [line for line in err.splitlines() if line.startswith("glx: interrupted")]
    command = line.split("resume with: ", 1)[1]
    assert command.startswith("python -m glx ") and f"hydra.run.dir={out}" in command
    assert "resume=true" in command and "n_iter=30" in command
    done = read_metrics(out / "metrics.jsonl")
    data = np.load(out / "data.npz")
    # every rollout of a completed iteration is in data.npz (and maybe the next one's)
    assert np.bincount(data["iteration"])[: len(done) + 1].tolist() == [L] * (len(done) + 1)
    assert list((out / "tb").glob("events.out.tfevents.*"))


def test_a_signal_during_an_iterations_bookkeeping_stops_the_run_after_it(small_cfg, tmp_path,
                                                                          monkeypatch):
    """SIGTERM as iteration 1's record starts to be written: the record (metrics.jsonl and
    TensorBoard), the model and the checkpoint are all written, then the run stops
    (``glx.signals.uninterrupted``). Raised at once, the ``Stop`` could leave TensorBoard's
    writer queue broken, and closing the writer then raised in its place (CI saw status 1)."""
    import threading

    import glx.runlog

    assert threading.current_thread() is threading.main_thread()  # else no handler is set
    real, sent = glx.runlog.RunLogger.log, []

    def log(self, record):
        if record.iteration == 1 and not sent:
            sent.append(signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)  # its handler runs before the next line
        real(self, record)

    monkeypatch.setattr(glx.runlog.RunLogger, "log", log)
    out = tmp_path / "run"
    with pytest.raises(RunInterrupted) as info:
        run(small_cfg("method=random", "n_iter=3"), output_dir=out)
    assert sent and info.value.exit_code == 128 + signal.SIGTERM
    assert info.value.last_iteration == 1
    assert [r["iteration"] for r in read_metrics(out / "metrics.jsonl")][-1] == 1
    assert load_checkpoint(RunDir(out))["iteration"] == 1
    assert RunDir(out).description().status == "interrupted"


# ---------------------------------------------------------------- faults
def _data(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "data.npz") as npz:
        return {k: npz[k] for k in npz.files}


def _assert_prefix(data: dict, reference: dict, n: int) -> None:
    """The first ``n`` transitions of ``data`` are exactly ``reference``'s."""
    for k in ("x", "u", "x_next", "iteration"):
        np.testing.assert_array_equal(data[k][:n], reference[k][:n])


def test_a_fit_that_raises_falls_back_to_the_previous_hyperparameters(small_cfg, tmp_path,
                                                                      monkeypatch):
    import glx.models.exact_gp as eg
    real, calls = eg.maximise_mll, [0]

    def flaky(*args, **kwargs):
        calls[0] += 1
        if calls[0] == 3:  # D_init, iteration 1, then iteration 2's fit fails
            from gpytorch.utils.errors import NotPSDError
            raise NotPSDError("Matrix not positive definite after repeatedly adding jitter")
        return real(*args, **kwargs)

    monkeypatch.setattr(eg, "maximise_mll", flaky)
    records = run(small_cfg("method=iglob", "n_iter=3"), output_dir=tmp_path)
    fits = [r.fit for r in records]
    assert [f["status"] for f in fits][1] == "failed" and fits[1]["fallback"] == "previous"
    assert "NotPSDError" in fits[1]["message"]
    assert fits[1]["outputscale"] == fits[0]["outputscale"]
    assert fits[1]["lengthscale"] == fits[0]["lengthscale"]
    assert fits[0]["fallback"] is None and fits[2]["fallback"] is None
    assert all(np.isfinite(r.onestep_rmse["thetadot"]) for r in records)
    assert np.bincount(_data(tmp_path)["iteration"]).tolist() == [L] * 4
    lines = read_metrics(tmp_path / "metrics.jsonl")
    assert lines[1]["fit"]["fallback"] == "previous"


def test_the_first_fit_failing_falls_back_to_the_initial_hyperparameters(small_cfg, tmp_path,
                                                                         monkeypatch):
    import glx.models.exact_gp as eg
    real, calls = eg.maximise_mll, [0]

    def first_fails(*args, **kwargs):
        calls[0] += 1
        if calls[0] == 1:
            raise torch.linalg.LinAlgError("boom")
        return real(*args, **kwargs)

    monkeypatch.setattr(eg, "maximise_mll", first_fails)
    records = run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    init = records[0].fit_init
    assert init["status"] == "failed" and init["fallback"] == "initial"
    assert list(init["outputscale"].values()) == [1.0] * 5  # the initial values, as they are
    assert records[0].fit["status"] != "failed"


def test_a_cholesky_failure_escalates_jitter_and_is_recorded(small_cfg, tmp_path,
                                                           monkeypatch):
    import glx.models.predictor as pred
    real, calls = pred._cholesky_ex, []

    def fails_twice(k):  # the plain factorisation and the first jitter fail
        calls.append(float(k.diagonal(dim1=-2, dim2=-1).max()))
        chol, info = real(k)
        return (chol, torch.ones_like(info)) if len(calls) % 3 in (1, 2) else (chol, info)

    monkeypatch.setattr(pred, "_cholesky_ex", fails_twice)
    records = run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    fit = records[0].fit
    # the second jitter level, relative to the largest diagonal entry, was used
    assert fit["jitter"] == pred.JITTERS[1] * calls[3]  # the same product
    assert fit["status"] != "failed" and fit["fallback"] is None
    assert np.isfinite(records[0].onestep_rmse["y"])


def test_a_kernel_beyond_any_jitter_uses_the_previous_fit(small_cfg, tmp_path, monkeypatch):
    import glx.models.predictor as pred
    real, builds = pred._cholesky_ex, [0]
    orig_build = pred.ExactPredictor.build.__func__

    def counting_build(cls, *args, **kwargs):
        builds[0] += 1
        return orig_build(cls, *args, **kwargs)

    def fails_on_third_build(k):
        chol, info = real(k)
        return (chol, torch.ones_like(info)) if builds[0] == 3 else (chol, info)

    monkeypatch.setattr(pred.ExactPredictor, "build", classmethod(counting_build))
    monkeypatch.setattr(pred, "_cholesky_ex", fails_on_third_build)
    records = run(small_cfg("method=random", "n_iter=2"), output_dir=tmp_path)
    # builds: D_init fit, iteration 1, iteration 2 (fails), then the previous fit's
    assert records[1].fit["fallback"] == "previous"
    assert "LinAlgError" in records[1].fit["message"]
    assert records[1].fit["outputscale"] == records[0].fit["outputscale"]


@pytest.mark.parametrize("fault", ["nan", "linalg"])
def test_planning_with_no_finite_restart_falls_back_to_random_actions(small_cfg, tmp_path,
                                                                      monkeypatch, fault):
    """A numerical failure of every restart (a NaN objective, a Cholesky factor that does
    not exist) leaves the iteration to random actions, and the records say so."""
    import glx.methods.planned as planned

    def broken(model, f0, actions):
        if fault == "linalg":
            raise torch.linalg.LinAlgError("the covariance is not positive definite")
        return torch.full((len(f0),), float("nan"), dtype=torch.float64) + 0 * actions.sum()

    monkeypatch.setattr(planned, "trajectory_entropy", broken)
    records = run(small_cfg("method=iglob", "n_iter=2"), output_dir=tmp_path)
    for r in records:
        assert r.plan["fallback"].startswith("random: none of the 2 restarts")
    data = _data(tmp_path)
    assert np.bincount(data["iteration"]).tolist() == [L] * 3
    assert np.all(np.abs(data["u"]) <= 3.5)


def test_a_bug_in_an_objective_crashes_the_run_and_keeps_the_data(small_cfg, tmp_path,
                                                                  monkeypatch):
    """A ``TypeError`` in an objective is no numerical failure: it is not turned into failed
    restarts and random actions, but ends the run with its traceback, ``run.json`` saying
    ``failed``, every transition collected so far saved."""
    import glx.methods.planned as planned

    def buggy(model, f0, actions):
        return model.entropy(f0, actions[:, 0]) * None  # a slip in a new objective

    monkeypatch.setattr(planned, "trajectory_entropy", buggy)
    with pytest.raises(TypeError):
        run(small_cfg("method=iglob", "n_iter=2"), output_dir=tmp_path)
    description = RunDir(tmp_path).description()
    assert description.status == "failed" and description.message.startswith("TypeError")
    assert np.bincount(_data(tmp_path)["iteration"]).tolist() == [L]  # D_init kept


def test_a_bug_in_a_method_ends_the_command_with_its_traceback(tmp_path):
    """From the command line: nonzero exit status, the traceback on stderr, run.json
    ``failed`` (a user's method in a module of their own, through ``--config-dir``, whose
    objective raises inside the planner)."""
    (tmp_path / "mymethods.py").write_text(
        "from glx.methods import Info\n\n"
        "class BrokenInfo(Info):  # its objective multiplies by None\n"
        "    def __init__(self, **kwargs):\n"
        "        super().__init__(**kwargs)\n"
        "        self.score = lambda model, f, u: model.entropy(f, u[:, 0]) * None\n")
    (tmp_path / "conf" / "method").mkdir(parents=True)
    (tmp_path / "conf" / "method" / "broken.yaml").write_text(
        "defaults:\n  - info\n  - _self_\n_target_: mymethods.BrokenInfo\n")
    env = {**os.environ, "MUJOCO_GL": "disable", "PYTHONPATH": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-m", "glx", "--config-dir", str(tmp_path / "conf"),
                           *SHRINK, "method=broken", f"hydra.run.dir={tmp_path / 'run'}"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr and "TypeError" in proc.stderr, proc.stderr[-2000:]
    assert RunDir(tmp_path / "run").description().status == "failed"
    assert (tmp_path / "run" / DATA).is_file()


def test_the_best_finite_restart_wins_when_some_are_not_finite():
    from glx.planning import LbfgsbPlanner

    d = torch.float64

    def objective(x):  # NaN in one corner of the box; a quadratic elsewhere
        f = ((x - 0.3) ** 2).sum(-1)
        bad = (x[:, 0] > 0.85) & (x[:, 1] > 0.85)
        return torch.where(bad, torch.full_like(f, float("nan")), f)

    init = torch.tensor([[0.9, 0.9], [-0.5, 0.1], [0.95, 0.99]], dtype=d)
    res = LbfgsbPlanner(restarts=3, maxiter=50).minimize(
        objective, -torch.ones(2, dtype=d), torch.ones(2, dtype=d), torch.Generator(),
        initial=init)
    assert torch.isinf(res.fvals[[0, 2]]).all() and float(res.fvals[1]) < 1e-20
    torch.testing.assert_close(res.x, torch.tensor([0.3, 0.3], dtype=d))


def test_a_non_finite_simulator_state_ends_the_rollout_and_keeps_what_came_before(
        small_cfg, tmp_path, monkeypatch):
    from glx.systems import CartPole
    clean = tmp_path / "clean"
    run(small_cfg("method=random", "n_iter=2"), output_dir=clean)
    real, calls = CartPole.step, [0]

    def diverges(self, x, u):
        calls[0] += len(x) == 1  # rollouts from x0 (the evaluator steps batches)
        nxt = real(self, x, u)
        if calls[0] == L + 5 and len(x) == 1:  # the 5th step of iteration 1's rollout
            nxt = torch.full_like(nxt, float("nan"))
        return nxt

    monkeypatch.setattr(CartPole, "step", diverges)
    faulty = tmp_path / "faulty"
    records = run(small_cfg("method=random", "n_iter=2"), output_dir=faulty)
    assert records[0].execute == {"steps": 4, "stopped": True}
    assert records[1].execute == {"steps": L, "stopped": False}
    data, reference = _data(faulty), _data(clean)
    assert np.bincount(data["iteration"]).tolist() == [L, 4, L]
    _assert_prefix(data, reference, L + 4)  # D_init and the 4 transitions before the fault
    assert np.isfinite(data["x_next"]).all() and records[0].n_samples == L + 4
    assert records[0].fit["status"] != "failed"  # refitted on what was kept


def test_mujoco_divergence_is_a_non_finite_state():
    from glx.systems import MjcfSystem
    sys_ = MjcfSystem(xml_path="reacher3")
    qpos, qvel = sys_.sim.step(np.zeros((2, 3)), np.array([[1e30, 0, 0], [1.0, 0, 0]]),
                               np.zeros((2, 3)))
    assert np.isnan(qpos[0]).all() and np.isnan(qvel[0]).all()
    assert np.isfinite(qpos[1]).all() and np.isfinite(qvel[1]).all()


# ------------------------------------------------------------ fit report
def test_fit_status_is_in_metrics_and_tensorboard(small_cfg, tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    records = run(small_cfg("method=sepa", "n_iter=2"), output_dir=tmp_path)
    for r in records:
        fit = r.fit
        assert fit["status"] in ("converged", "maxiter", "line_search", "stopped")
        assert fit["iterations"] >= 1 and np.isfinite(fit["mll"])
        assert set(fit["outputscale"]) == {"y", "ydot", "sin_theta", "cos_theta", "thetadot"}
        assert all(len(v) == 6 for v in fit["lengthscale"].values())  # 5 GP states + u
    assert records[0].fit_init is not None and records[1].fit_init is None
    acc = EventAccumulator(str(tmp_path / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"fit/mll", "fit/iterations", "fit/converged", "fit/noise/y",
            "fit/outputscale/thetadot", "execute/steps"} <= tags
    assert [e.value for e in acc.Scalars("fit/mll")] == pytest.approx(
        [r.fit["mll"] for r in records], rel=1e-6)


def test_run_dir_is_logged_at_start_and_end(small_cfg, tmp_path, caplog):
    with caplog.at_level("INFO", logger="glx"):
        run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    lines = [r.getMessage() for r in caplog.records if "run dir:" in r.getMessage()]
    assert len(lines) == 2 and all(str(tmp_path) in m for m in lines)


def _hparams_sessions(tb_dir):
    """(settings, metric tags, ended) of the HParams summaries in ``tb_dir``."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.plugins.hparams import plugin_data_pb2
    settings, metrics, ended = {}, [], False
    for path in sorted(tb_dir.glob("events.out.tfevents.*")):
        for event in EventFileLoader(str(path)).Load():
            for value in event.summary.value:
                if value.metadata.plugin_data.plugin_name != "hparams":
                    continue
                data = plugin_data_pb2.HParamsPluginData.FromString(
                    value.metadata.plugin_data.content)
                if data.HasField("experiment"):
                    metrics = [m.name.tag for m in data.experiment.metric_infos]
                elif data.HasField("session_start_info"):
                    for k, v in data.session_start_info.hparams.items():
                        settings[k] = v.WhichOneof("kind") and getattr(v, v.WhichOneof("kind"))
                elif data.HasField("session_end_info"):
                    ended = True
    return settings, metrics, ended


def test_hparams_hold_every_setting_from_the_first_iteration(small_cfg, tmp_path):
    cfg = small_cfg("method=iglob", "n_iter=2", "method.Q_T=7", "planner.restarts=3")
    records = run(cfg, output_dir=tmp_path)
    settings, metrics, ended = _hparams_sessions(tmp_path / "tb")
    assert settings["system_name"] == "cartpole"
    assert settings["method._target_"] == "glx.methods.IGlob"
    assert settings["method.Q_T"] == 7.0 and settings["planner.restarts"] == 3.0
    assert settings["method.M"] == 2.0 and "model.fit_starts" in settings  # derived: 12 - 10
    assert "method.planner.restarts" not in settings
    assert "onestep_rmse/thetadot" in metrics and "exploration_ratio" in metrics
    assert ended and len(records) == 2


def test_hparams_are_written_with_the_first_record(tmp_path):
    from glx.outputs import Record, RunDir
    from glx.runlog import RunLogger
    logger = RunLogger(RunDir(tmp_path), hparams={"seed": 3, "system_name": "pendulum"})
    logger.log(Record(iteration=0, n_samples=5, onestep_rmse={"a": 1.0}, onestep_mape={},
                      longterm_rmse={}, longterm_mape={}, exploration_ratio=0.1))
    logger.writer.flush()
    settings, metrics, ended = _hparams_sessions(tmp_path / "tb")
    assert settings == {"seed": 3.0, "system_name": "pendulum"}
    assert set(metrics) == {"onestep_rmse/a", "exploration_ratio"} and not ended
    logger.finish()
    logger.close()
    assert _hparams_sessions(tmp_path / "tb")[2]
