"""The paper's figures (Figs. 2-15) from a sweep's groups: one function per kind of figure.

Every figure is drawn for a page: panels 2.4 in wide with 8-pt text, so a figure of
three panels fits a two-column paper's text width and stays readable there; the
legend sits under the panels (never clipped: files are saved with a tight bounding
box). A line is the groups' centre per iteration and its band the spread, both
chosen by ``FigureOptions.band``: ``iqr`` (default: median and inter-quartile
range, which stays readable for five methods), ``std`` (mean ± standard
deviation) or ``sem`` (mean ± standard error). Bands of quantities that cannot be
negative stop at zero, and on a log axis at the axis' floor. The x axis counts
samples, with the iteration on top, and has a tick for every group's sample count.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from glx.outputs import DIMENSION_METRICS
from glx.report.sweep import Group
from glx.report.tables import TITLES

BANDS = ("iqr", "std", "sem")
FORMATS = ("png", "pdf", "svg")
PANEL_W, PANEL_H, FONT = 2.4, 1.9, 8


@dataclass(frozen=True)
class FigureOptions:
    """How figures are drawn and saved.

    Attributes:
        formats: file formats (``png``, ``pdf``, ``svg``), one file each.
        dpi: resolution of raster formats.
        band: ``iqr``, ``std`` or ``sem`` (see the module docstring).
        mark: ``(iteration, text)``: a dotted line at that iteration, named in the legend.
    """

    formats: tuple[str, ...] = ("png",)
    dpi: int = 200
    band: str = "iqr"
    mark: tuple[int, str] | None = None

    def __post_init__(self) -> None:
        bad = [f for f in self.formats if f not in FORMATS]
        if bad or not self.formats:
            raise ValueError(f"figure formats must be among {FORMATS}, got {list(self.formats)}")
        if self.band not in BANDS:
            raise ValueError(f"band must be one of {BANDS}, got {self.band!r}")
        if int(self.dpi) < 10:
            raise ValueError(f"dpi must be >= 10, got {self.dpi}")


def centre_and_band(values: list[float], band: str) -> tuple[float, float, float]:
    """``(centre, low, high)`` of one iteration's values across seeds."""
    if band == "iqr":
        if len(values) == 1:
            return values[0], values[0], values[0]
        q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
        return q2, q1, q3
    mean = statistics.fmean(values)
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    half = sd / math.sqrt(len(values)) if band == "sem" else sd
    return mean, mean - half, mean + half


def band_caption(band: str, seeds: list[int]) -> str:
    """What a figure's lines and bands are, e.g. "median over 20 seeds, band: quartiles"."""
    k = str(seeds[0]) if len(set(seeds)) == 1 else f"{min(seeds)}-{max(seeds)}"
    over = f"over {k} seed{'s' if k != '1' else ''}"
    if set(seeds) == {1}:
        return f"one run per group ({over}), no band"
    return {"iqr": f"line: median {over}; band: inter-quartile range",
            "std": f"line: mean {over}; band: ± 1 standard deviation",
            "sem": f"line: mean {over}; band: ± 1 standard error of the mean"}[band]


def pyplot_style():
    """matplotlib's pyplot (headless) and the rc settings of every glx figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, {"font.size": FONT, "axes.titlesize": FONT + 1, "axes.labelsize": FONT,
                 "xtick.labelsize": FONT - 1, "ytick.labelsize": FONT - 1,
                 "legend.fontsize": FONT, "axes.spines.top": True, "axes.spines.right": False}


def _curve(ax, groups: list[Group], tag: str, band: str, nonnegative: bool) -> list[float]:
    """Draw each group's centre line and band on ``ax``; returns every centre value."""
    centres = []
    for i, g in enumerate(groups):
        stats = [centre_and_band(v, band) for v in g.per_iteration(tag)]
        mid = [s[0] for s in stats]
        lo = [max(s[1], 0.0) if nonnegative else s[1] for s in stats]
        hi = [s[2] for s in stats]
        centres += mid
        ax.plot(g.samples, mid, marker="o", ms=2.5, lw=1.2, color=f"C{i}", label=g.label)
        if len(g.runs) > 1:
            ax.fill_between(g.samples, lo, hi, color=f"C{i}", alpha=0.14, lw=0)
    return centres


def log_y(ax) -> None:
    """A log y axis with 1-2-5 ticks labelled as plain numbers (0.5, not matplotlib's
    5×10⁻¹ on an axis within a decade), the other minor ticks unlabelled."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _axes(ax, groups: list[Group], centres: list[float], log_ok: bool,
          mark: tuple[int, str] | None) -> bool:
    """Ticks from every group, the iteration axis on top, a log y axis where the
    centres span more than a decade; returns whether the axis is logarithmic."""
    samples = sorted({round(x) for g in groups for x in g.samples})
    its = {round(x): it for g in groups for x, it in zip(g.samples, g.iterations, strict=True)}
    ax.set_xticks(samples, [str(x) for x in samples],
                  rotation=45 if len(samples) > 6 else 0)
    top = ax.secondary_xaxis("top")
    top.set_xticks(samples, [str(its[x]) for x in samples])
    top.set_xlabel("iteration")
    ax.set_xlabel("number of samples")
    positive = [c for c in centres if c > 0]
    log = log_ok and bool(positive) and len(positive) == len(centres) and \
        max(positive) > 10 * min(positive)
    if log:
        log_y(ax)
        ax.set_ylim(bottom=min(positive) / 2)
    if mark is not None and mark[0] in its.values():
        x = next(s for s, it in its.items() if it == mark[0])
        ax.axvline(x, color="0.4", ls=":", lw=1)
    ax.grid(alpha=0.25, lw=0.5)
    return log


def _finish(plt, fig, axes, out: Path, name: str, opts: FigureOptions) -> list[Path]:
    import matplotlib

    handles, labels = axes[0].get_legend_handles_labels()
    if opts.mark is not None:
        handles.append(matplotlib.lines.Line2D([], [], color="0.4", ls=":"))
        labels.append(opts.mark[1])
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=max(1, min(len(labels), int(fig.get_figwidth() // 2.2))), frameon=False)
    return save(plt, fig, out, name, opts)


def save(plt, fig, out: Path, name: str, opts: FigureOptions) -> list[Path]:
    """``fig`` as ``<out>/<name>.<format>`` for each format (tight, so nothing is cut off)."""
    paths = []
    for fmt in opts.formats:
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=opts.dpi, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths


def learning_curves(groups: list[Group], family: str, dims: list[str], units: dict[str, str],
                    labels: dict[str, str], out: Path, opts: FigureOptions) -> list[Path]:
    """One metric against the number of samples, a panel per GP-state dimension
    (Figs. 2-13) or one panel for a scalar (Figs. 14, 15)."""
    plt, style = pyplot_style()
    what = TITLES[family][1]
    tags = [(f"{family}/{d}", d) for d in dims] if family in DIMENSION_METRICS else [(family, "")]
    ncols = min(3, len(tags))
    nrows = math.ceil(len(tags) / ncols)
    nonnegative = family != "entropy_sum"
    with plt.rc_context(style):
        fig, axes = plt.subplots(nrows, ncols, squeeze=False, layout="constrained",
                                 figsize=(PANEL_W * ncols + 0.3, PANEL_H * nrows + 0.4))
        flat = list(axes.flat)
        for ax in flat[len(tags):]:
            ax.set_visible(False)
        for ax, (tag, dim) in zip(flat, tags, strict=False):
            centres = _curve(ax, groups, tag, opts.band, nonnegative)
            _axes(ax, groups, centres, log_ok=nonnegative, mark=opts.mark)
            unit = units.get(dim, "")
            ax.set_ylabel(f"{what} [{unit}]" if unit and "RMSE" in what else what)
            if dim:
                ax.set_title(labels.get(dim, dim))
        fig.suptitle(TITLES[family][0], fontsize=FONT + 1)
        return _finish(plt, fig, flat, out, family, opts)


#: the figures every report draws: ``(file stem, drawing function)``; a function takes
#: the groups, the record family, the dimensions, units, labels, the out dir and options
FIGURES: list[tuple[str, Callable[..., list[Path]]]] = [
    (family, learning_curves) for family in TITLES]


def write_figures(groups: list[Group], dims: list[str], units: dict[str, str],
                  labels: dict[str, str], out: Path, opts: FigureOptions) -> list[Path]:
    """Every figure of ``FIGURES`` for one system's groups; returns the files written."""
    paths: list[Path] = []
    for name, draw in FIGURES:
        paths += draw(groups, name, dims, units, labels, out, opts)
    return paths


def captions(groups: list[Group], band: str) -> str:
    """The sentence every figure of these groups is described by in ``report.md``."""
    return band_caption(band, [len(g.runs) for g in groups]) + (
        "; a log y axis where the lines span more than a decade")
