"""Where each method went: planned against executed paths, and how often targets were reached.

The figure draws, for one seed and iteration, a panel per group in a 2-D projection
of the evaluation box (two box coordinates; the system's default, or chosen): the
executed path of the true system (solid), the planning model's mean rollout of the
same actions from x0 (dashed), the method's own planned informative segment where it
has one (dotted: iGlob's eq. 17 rollout from x̄0, Glob's eq. 16 from the predicted
x_{M+1}), in a closed-loop run each re-plan's mean rollout from the state it was made
at (green, dashed), the steered-to target (a cross) and the box. It reads each run's
``paths.npz`` (``glx.data.Paths``); runs without one are skipped.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import numpy as np

from glx.outputs import REACHED_WITHIN, RunDescription, RunDir
from glx.report.figures import FONT, PANEL_H, PANEL_W, FigureOptions, pyplot_style, save
from glx.report.sweep import Group
from glx.report.tables import num


def _share(values: list[bool]) -> str:
    return f"{100 * statistics.fmean(values):.0f} %" if values else "-"


def reach_rows(groups: list[Group]) -> list[str]:
    """Markdown rows: per group that steers or plans a segment, how its plans fared."""
    rows = [f"| group | targets | reached within {REACHED_WITHIN} half-widths | on the box's "
            "boundary | closest approach (median, half-widths) | segment start: model vs "
            "true (median, half-widths) |", "|---|---|---|---|---|---|"]
    for g in groups:
        plans = [r.plan or {} for run in g.runs for r in run.records]
        reached = [p["target_reached"] for p in plans if "target_reached" in p]
        boundary = [p["target_on_boundary"] for p in plans if "target_on_boundary" in p]
        closest = [p["target_closest_distance"] for p in plans if "target_closest_distance" in p]
        error = [p["segment_start_error"] for p in plans if "segment_start_error" in p]
        if not (closest or error):
            continue
        rows.append(f"| {g.label} | {len(closest)} | {_share(reached)} | {_share(boundary)} | "
                    f"{num(statistics.median(closest)) if closest else '-'} | "
                    f"{num(statistics.median(error)) if error else '-'} |")
    return rows if len(rows) > 2 else []


def _pick(group: Group, seed: int | None, iteration: int | None):
    """The chosen run's paths and row: the given seed (default: the smallest) and
    iteration (default: 1)."""
    runs = sorted(group.runs, key=lambda r: r.seed)
    if seed is not None:
        runs = [r for r in runs if r.seed == seed]
    for run in runs:
        paths = RunDir(run.path).trajectories()
        if paths is None:
            continue
        want = iteration if iteration is not None else paths.iteration[0]
        if want in paths.iteration:
            return run.seed, want, paths, paths.iteration.index(want)
    return None


def broken_at_wraps(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``q`` (`H x d` box coordinates, NaN rows dropped) with a NaN row wherever one step
    jumps by more than half the box in some coordinate: an angle wrapping from +pi to
    -pi (no system moves that far in one step otherwise), so the line breaks there
    instead of crossing the panel."""
    q = q[np.isfinite(q).all(-1)]
    if len(q) < 2:
        return q
    jump = (np.abs(np.diff(q, axis=0)) > 0.5 * (hi - lo)).any(-1)
    return np.insert(q, np.flatnonzero(jump) + 1, np.nan, axis=0)


def _coords(desc: RunDescription, pair: tuple[str, str]) -> tuple[int, int]:
    missing = [c for c in pair if c not in desc.box_names]
    if missing:
        raise ValueError(f"projection {','.join(pair)}: no box coordinates {missing}; the "
                         f"system's are {desc.box_names}")
    return desc.box_names.index(pair[0]), desc.box_names.index(pair[1])


def trajectory_figure(groups: list[Group], desc: RunDescription, out: Path,
                      opts: FigureOptions, seed: int | None = None,
                      iteration: int | None = None,
                      projection: tuple[str, str] | None = None) -> list[Path]:
    """``trajectories.<format>``: one panel per group (see the module docstring)."""
    picked = [(g, _pick(g, seed, iteration)) for g in groups]
    picked = [(g, p) for g, p in picked if p is not None]
    if not picked:  # no run wrote paths.npz (runs of glx < 0.2)
        return []
    pair = projection or tuple(desc.projection[:2]) or tuple(desc.box_names[:2])
    ix, iy = _coords(desc, pair)
    plt, style = pyplot_style()
    ncols = min(3, len(picked))
    nrows = math.ceil(len(picked) / ncols)
    lo, hi = np.asarray(desc.box_low), np.asarray(desc.box_high)
    with plt.rc_context(style):
        fig, axes = plt.subplots(nrows, ncols, squeeze=False, layout="constrained",
                                 figsize=(PANEL_W * ncols + 0.3, PANEL_H * 1.15 * nrows + 0.5))
        flat = list(axes.flat)
        for ax in flat[len(picked):]:
            ax.set_visible(False)
        for ax, (g, (s, it, paths, k)) in zip(flat, picked, strict=False):
            ax.add_patch(plt.Rectangle((lo[ix], lo[iy]), hi[ix] - lo[ix], hi[iy] - lo[iy],
                                       fill=False, lw=0.8, color="0.5"))
            for name, style_ in (("executed", {"color": "k", "lw": 1.3}),
                                 ("predicted", {"color": "C0", "lw": 1.1, "ls": "--"}),
                                 ("planned", {"color": "C3", "lw": 1.1, "ls": ":"})):
                q = broken_at_wraps(np.asarray(getattr(paths, name)[k]), lo, hi)
                if len(q):
                    ax.plot(q[:, ix], q[:, iy], label=name, **style_)
            for j in (j for j, i in enumerate(paths.replan_iteration) if i == it):
                q = broken_at_wraps(np.asarray(paths.replan_planned[j]), lo, hi)
                if len(q):  # closed loop: what each re-plan predicted from where it was
                    ax.plot(q[:, ix], q[:, iy], color="C2", lw=0.9, ls="--",
                            label="re-planned")
                    ax.plot(q[0, ix], q[0, iy], "o", color="C2", ms=2.5)
            target = np.asarray(paths.target[k])
            if np.isfinite(target).all():
                ax.plot(target[ix], target[iy], "x", color="C3", ms=7, mew=1.8,
                        label="target")
            start = np.asarray(paths.executed[k][0])
            ax.plot(start[ix], start[iy], "o", color="k", ms=3.5, label="x0")
            ax.set_title(f"{g.label} (seed {s}, iteration {it})", fontsize=FONT)
            ax.set_xlabel(pair[0])
            ax.set_ylabel(pair[1])
            pad_x, pad_y = 0.06 * (hi[ix] - lo[ix]), 0.06 * (hi[iy] - lo[iy])
            ax.set_xlim(lo[ix] - pad_x, hi[ix] + pad_x)
            ax.set_ylim(lo[iy] - pad_y, hi[iy] + pad_y)
        handles, labels = {}, []
        for ax in flat[:len(picked)]:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                handles.setdefault(lab, h)
        labels = list(handles)
        fig.legend([handles[lab] for lab in labels], labels, loc="upper center",
                   bbox_to_anchor=(0.5, 0.0), ncol=len(labels), frameon=False)
        fig.suptitle(f"Planned and executed paths ({pair[0]}, {pair[1]})", fontsize=FONT + 1)
        return save(plt, fig, out, "trajectories", opts)
