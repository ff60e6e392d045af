"""Speed measurements behind glx's implementation choices (run by hand, not a test).

    python benchmarks/speed.py [--repeats 7]

1. Shooting through the GP: the fast exact predictor vs GPyTorch's posterior, for a
   41-step mean rollout with gradients (what the planner evaluates per L-BFGS-B step).
2. Hyperparameter fit with 1 vs 2 torch intra-op threads (the default is 1), and
   glx's batched per-output fit vs botorch's ``fit_gpytorch_mll``.
3. MuJoCo one-step map: raw ``mujoco`` bindings vs dm_control's ``Physics``.

Medians (and the ratio of medians) of ``--repeats`` runs, all in one process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import gpytorch  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from glx.build import model_kwargs  # noqa: E402
from glx.models import ExactGPModel  # noqa: E402
from glx.models.gpytorch_reference import exact_settings, fitted_gpytorch_model  # noqa: E402
from glx.systems import CartPole, Reacher2  # noqa: E402


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def fitted_cartpole_gp(n: int) -> tuple[CartPole, ExactGPModel]:
    sys = CartPole()
    gen = torch.Generator().manual_seed(0)
    actions = sys.sample_actions(n, gen)
    f = sys.features(sys.rollout(actions))
    model = ExactGPModel(**model_kwargs(sys))
    model.fit(f[:-1], actions, f[1:])
    return sys, model


def bench_predictor(repeats: int) -> list[str]:
    torch.set_num_threads(1)
    sys, model = fitted_cartpole_gp(205)
    gp = fitted_gpytorch_model(model)
    gp.eval()
    f0 = sys.features(sys.x0).expand(8, -1)
    acts = torch.zeros(8, 41, 1, dtype=torch.float64, requires_grad=True)

    def fast():  # one prediction at a time, as any DynamicsModel can
        f, total = f0, 0.0
        for t in range(41):
            f, var = model.predict(f, acts[:, t])
            total = total + var.log().sum()
        total.backward()

    def fused():  # the exact GP's whole-rollout op (what the planner uses)
        _, var = model.mean_rollout(f0, acts)
        var.log().sum().backward()

    def reference():
        f, total = f0, 0.0
        with exact_settings(), gpytorch.settings.fast_pred_var(False):
            for t in range(41):
                z = model.input_transform(torch.cat([f, acts[:, t]], -1))
                post = gp(z.expand(5, *z.shape))
                mean = post.mean.T * model.y_scale
                f = mean
                total = total + (post.variance.T + model.noise).log().sum()
        total.backward()

    t_fast, t_ref = median_time(fast, repeats), median_time(reference, repeats)
    t_fused = median_time(fused, repeats)
    return ["## 41-step mean rollout with gradients, 8 restarts, N = 205 (cart-pole GP)",
            f"- fused rollout (ExactGPModel.mean_rollout): {t_fused * 1e3:.1f} ms",
            f"- fast exact predictor, step by step: {t_fast * 1e3:.1f} ms",
            f"- GPyTorch posterior (fast_pred_var off): {t_ref * 1e3:.1f} ms",
            f"- ratio: {t_ref / t_fast:.1f}x"]


def bench_threads(repeats: int) -> list[str]:
    sys = Reacher2()
    gen = torch.Generator().manual_seed(0)
    actions = sys.sample_actions(244, gen)
    f = sys.features(sys.rollout(actions))
    out = ["## Hyperparameter fit, reacher2, N = 244 (4 rollouts)"]
    times = {}
    for fitter, threads in (("botorch", 1), ("batched", 1), ("batched", 2)):
        torch.set_num_threads(threads)
        model = ExactGPModel(**model_kwargs(sys), fitter=fitter)
        times[fitter, threads] = median_time(lambda m=model: m.fit(f[:-1], actions, f[1:]),
                                             max(3, repeats // 2))
        out.append(f"- {fitter}, {threads} thread(s): {times[fitter, threads]:.2f} s")
    out.append(f"- botorch / batched (1 thread): "
               f"{times['botorch', 1] / times['batched', 1]:.1f}x; batched 2 / 1 threads: "
               f"{times['batched', 2] / times['batched', 1]:.2f}")
    torch.set_num_threads(1)
    return out


def bench_mujoco(repeats: int) -> list[str]:
    from dm_control import mujoco as dm_mujoco

    sys = Reacher2()
    gen = torch.Generator().manual_seed(0)
    x = sys.sample_states(1250, gen)
    u = sys.sample_actions(1250, gen).numpy()
    qpos, qvel = sys.decode(x)
    physics = dm_mujoco.Physics.from_xml_path(str(sys.xml_path))

    def raw():
        sys.sim.step(qpos, qvel, u)

    def dm():
        for b in range(len(qpos)):
            with physics.reset_context():
                physics.data.qpos[:] = qpos[b]
                physics.data.qvel[:] = qvel[b]
            physics.set_control(u[b])
            physics.step()

    t_raw, t_dm = median_time(raw, repeats), median_time(dm, repeats)
    return ["## MuJoCo one-step map, reacher2, 1250 states",
            f"- raw mujoco (mj_resetData + mj_step): {t_raw * 1e3:.1f} ms",
            f"- dm_control Physics (reset_context + step): {t_dm * 1e3:.1f} ms",
            f"- ratio: {t_dm / t_raw:.1f}x"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    lines = [f"torch {torch.__version__}, gpytorch {gpytorch.__version__}, "
             f"numpy {np.__version__}, {os.cpu_count()} CPUs"]
    for bench in (bench_predictor, bench_threads, bench_mujoco):
        lines += ["", *bench(args.repeats)]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
