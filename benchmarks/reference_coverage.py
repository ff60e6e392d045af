"""How much of the GP does `mi`'s reference set pin down, at R = 256, 1024, 4096 points?

    python benchmarks/reference_coverage.py [--system cartpole] [--target delta]
        [--n-iter 4] [--seed 0] [--sizes 256 1024 4096] [--test 2000]

`mi` maximises what a rollout's observations tell about the GP at a reference set R
(``glx.planning.objectives.mutual_information``). Where R is too coarse for an output,
knowing the GP at R leaves much of its variance elsewhere in the box unexplained, and the
information about R says little about the error the model is scored on. This runs `mi` for
``--n-iter`` iterations and, on its last fitted model, prints per output and per R: the
posterior variance at uniform test points in the box (the evaluation's kind of points,
from a seed of their own), the variance left once the GP at R is known as well,
``Var[f(z) | D, f(R)] = Sigma(z, z) - Sigma(z, R) Sigma(R, R)^-1 Sigma(R, z)``, as a share
of the first and as a multiple of the fitted noise variance (the level below which a
rollout's observations cannot resolve f). R is drawn as `mi` draws it
(``glx.methods.mi.ReferenceDraw``, from the run's ``method.reference_seed``).
"""

from __future__ import annotations

import argparse
import tempfile

import torch

import glx
from glx.errors import UsageError
from glx.methods.mi import ReferenceDraw
from glx.models.base import DynamicsModel
from glx.planning.covariances import ReferenceSet

TEST_SEED, CHUNK = 7, 500


def leftover(model: DynamicsModel, points, reference: ReferenceSet
             ) -> tuple[torch.Tensor, torch.Tensor]:
    """Posterior variance at ``points`` and what is left of it given f(R): `m x P` each."""
    cov = model.covariance(points, points).diagonal(dim1=-2, dim2=-1)
    w = torch.linalg.solve_triangular(reference.chol,
                                      model.covariance(reference.points, points), upper=False)
    return cov, cov - (w * w).sum(-2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="cartpole")
    parser.add_argument("--target", default="delta", help="model.target")
    parser.add_argument("--n-iter", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 1024, 4096])
    parser.add_argument("--test", type=int, default=2000)
    args = parser.parse_args()
    overrides = [f"system={args.system}", "method=mi", f"model.target={args.target}",
                 f"n_iter={args.n_iter}", f"seed={args.seed}", "progress=false"]
    try:  # a bad setting is a one-line error before the run
        glx.check(overrides)
    except UsageError as err:
        parser.error(str(err))
    with tempfile.TemporaryDirectory() as tmp:
        run = glx.experiment(overrides, run_dir=tmp)
    model, system = run.model, run.system
    gen = torch.Generator().manual_seed(TEST_SEED)
    f, u = system.features(system.sample_states(args.test, gen)), \
        system.sample_actions(args.test, gen)
    noise = model.noise_variance()
    names = list(system.feature_names)  # output j predicts GP-state dimension j
    print(f"{args.system}, model.target={args.target}, mi after {args.n_iter} iterations "
          f"(seed {args.seed}, {model.n_train} training points), {args.test} test points")
    print("| R | output | posterior var (mean) | left given f(R): share | left ÷ noise "
          "(mean) | left ÷ noise (90th pct) |")
    print("|---|---|---|---|---|---|")
    for size in args.sizes:
        draw = ReferenceDraw(size, int(run.config.method.reference_seed), False)
        reference = ReferenceSet.build(model, *draw.inputs(system))
        with torch.no_grad():
            parts = [leftover(model, model.covariance_points(f[i:i + CHUNK], u[i:i + CHUNK]),
                              reference) for i in range(0, args.test, CHUNK)]
        var = torch.cat([p[0] for p in parts], -1)
        left = torch.cat([p[1] for p in parts], -1).clamp_min(0.0)
        for j, name in enumerate(names):
            ratio = left[j] / noise[j]
            print(f"| {size} | {name} | {var[j].mean():.3g} | "
                  f"{(left[j].mean() / var[j].mean()):.3g} | {ratio.mean():.3g} | "
                  f"{ratio.quantile(0.9):.3g} |")


if __name__ == "__main__":
    main()
