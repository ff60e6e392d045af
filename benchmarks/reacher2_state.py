"""Does Reacher-v2's GP state determine its next state along the arm's visits?

    python benchmarks/reacher2_state.py [--rollouts 192] [--steps 41] [--seed 0]

The GP state holds the fingertip velocity ``v = J(θ) θ̇``, and ``J`` is singular where the
arm is stretched (x0). Along uniform-random-action rollouts from x0, with MuJoCo's joint
state kept, this prints: how far the next GP state computed from the GP state alone
(``Reacher2.step``, which decodes ``θ̇`` by least squares) lies from the true next one;
the conditioning of ``J`` at the visited states; and how much the next fingertip velocity
moves per unit change of the current one along ``J``'s weakest direction.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from glx.systems.reacher import Reacher2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=192)
    parser.add_argument("--steps", type=int, default=41)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    system = Reacher2()
    sim, rng = system.sim, np.random.default_rng(args.seed)
    qpos = np.tile(sim.model.qpos0, (args.rollouts, 1)).astype(np.float64)
    qvel = np.zeros((args.rollouts, sim.model.nv))
    low, high = sim.ctrl_range[:, 0], sim.ctrl_range[:, 1]
    visits = []
    for _ in range(args.steps):
        u = rng.uniform(low, high, size=(args.rollouts, len(low)))
        visits.append((qpos.copy(), qvel.copy(), u))
        qpos, qvel = sim.step(qpos, qvel, u)
    pos, vel, act = (np.concatenate(v) for v in zip(*visits, strict=True))
    f = system.encode(pos, vel)
    true_next = system.encode(*sim.step(pos, vel, act))
    from_state = system.features(system.step(f, torch.from_numpy(act)))
    names = system.feature_names
    gap = ((true_next - from_state) ** 2).mean(0).sqrt()
    persist = ((true_next - f) ** 2).mean(0).sqrt()
    print(f"{len(pos)} visited states of {args.rollouts} rollouts x {args.steps} steps")
    print("next GP state from the GP state alone, RMSE off the true one:",
          dict(zip(names, gap.numpy().round(6).tolist(), strict=True)))
    print("persistence (x' = x), RMSE:", dict(zip(names, persist.numpy().round(4).tolist(),
                                                   strict=True)))
    jac = system.jacobian(pos)
    sv = np.linalg.svd(jac, compute_uv=False)
    with np.errstate(divide="ignore"):
        cond = sv[:, 0] / sv[:, 1]
    print(f"cond(J): median {np.median(cond):.1f}, 90 % quantile {np.quantile(cond, 0.9):.0f}"
          f"; |sin θ2| < 0.05 at {np.mean(np.abs(np.sin(pos[:, 1])) < 0.05):.0%} of states")
    # J's weakest direction where J has one (x0 itself, exactly singular, has none)
    regular = np.flatnonzero(sv[:, 1] > 1e-12 * sv[:, 0])
    eps, gains = 1e-4, []
    for i in rng.choice(regular, min(300, len(regular)), replace=False):
        left, _, _ = np.linalg.svd(jac[i])
        dq = np.linalg.lstsq(jac[i], left[:, 1] * eps, rcond=None)[0]
        a = system.encode(*sim.step(pos[i:i + 1], vel[i:i + 1], act[i:i + 1]))[0, 4:]
        b = system.encode(*sim.step(pos[i:i + 1], vel[i:i + 1] + dq, act[i:i + 1]))[0, 4:]
        gains.append(float(np.linalg.norm(b - a) / np.linalg.norm(jac[i] @ dq)))
    print(f"|dv'| / |dv| along J's weakest direction ({len(gains)} states where J is "
          f"regular): median {np.median(gains):.2f}, 90 % quantile {np.quantile(gains, 0.9):.2f}")


if __name__ == "__main__":
    main()
