"""The report's figures for a paper: formats, bands, ticks, legends, labels.

Sweeps are written by hand (config, run.json, records), so the tests can shape
groups of different lengths and long labels cheaply.
"""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest
from omegaconf import OmegaConf

from glx.outputs import Record, RunDescription, RunDir
from glx.report import FigureOptions, load_sweep, write_report
from glx.report.figures import centre_and_band

matplotlib.use("Agg")
DIMS = ["y", "ydot"]


def _run(root, name, method, seed, samples, values, extra=None):
    d = RunDir(root / name)
    d.path.mkdir(parents=True)
    cfg = {"system_name": "toy", "seed": seed, "n_iter": len(samples), "method":
           {"_target_": f"glx.methods.{method.capitalize()}", **(extra or {})},
           "system": {"_target_": "x", "velocity_limit": {"a": 1.0 + seed}}}
    (d / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    d.write_description(RunDescription(
        system_name="toy", feature_names=DIMS, feature_units=["m", "m/s"],
        feature_labels=["y", "ẏ"], box_names=["y", "ydot"], method=method, family="x",
        order=0, n_iter=len(samples), status="complete"))
    with (d / "metrics.jsonl").open("w") as fh:
        for i, (n, v) in enumerate(zip(samples, values, strict=True), start=1):
            rec = Record(iteration=i, n_samples=n, onestep_rmse={"y": v, "ydot": 2 * v},
                         onestep_mape={"y": v, "ydot": v}, longterm_rmse={"y": v, "ydot": v},
                         longterm_mape={"y": v, "ydot": v}, exploration_ratio=0.1 * i,
                         entropy_sum=-10.0 * i, time={"fit": 1.0}, wall_s=1.0,
                         peak_rss_mb=1.0)
            fh.write(json.dumps(rec.to_json()) + "\n")


@pytest.fixture
def sweep(tmp_path):
    """Two groups of different lengths and sample counts; values near zero with a large
    spread (so a ±std band would cross zero)."""
    for seed, vals in enumerate([[0.01, 0.5, 0.02], [2.0, 0.01, 0.03], [0.02, 0.03, 0.01]]):
        _run(tmp_path, f"a_seed{seed}", "alpha", seed, [10, 20, 30], vals)
    for seed in range(2):
        _run(tmp_path, f"b_seed{seed}", "beta", seed, [12, 24], [0.5, 0.2 + seed])
    return tmp_path


def test_pdf_svg_and_png_at_a_dpi(sweep, tmp_path):
    out = tmp_path / "report"
    written = write_report(load_sweep(sweep), out, FigureOptions(formats=("png", "pdf", "svg"),
                                                                 dpi=120))
    for stem in ("onestep_rmse", "exploration_ratio", "entropy_sum"):
        for fmt in ("png", "pdf", "svg"):
            assert (out / f"{stem}.{fmt}") in written and (out / f"{stem}.{fmt}").stat().st_size
    assert (out / "onestep_rmse.pdf").read_bytes()[:4] == b"%PDF"
    from PIL import Image

    with Image.open(out / "onestep_rmse.png") as png:
        assert round(png.info["dpi"][0]) == 120
        width = png.size[0]
    write_report(load_sweep(sweep), tmp_path / "twice", FigureOptions(dpi=240))
    with Image.open(tmp_path / "twice" / "onestep_rmse.png") as png:
        assert png.size[0] == pytest.approx(2 * width, rel=0.02)  # the same figure, twice the dots
    assert b"<svg" in (out / "onestep_rmse.svg").read_bytes()[:500]
    with pytest.raises(ValueError, match="figure formats"):
        FigureOptions(formats=("jpg",))
    with pytest.raises(ValueError, match="band must be one of"):
        FigureOptions(band="minmax")


@pytest.mark.parametrize("band", ["iqr", "std", "sem"])
def test_bands_of_non_negative_quantities_never_go_below_zero(sweep, tmp_path, band,
                                                              monkeypatch):
    from matplotlib.axes import Axes

    drawn = []
    real = Axes.fill_between

    def record(self, x, lo, hi, **kw):
        drawn.append((self, list(lo)))
        return real(self, x, lo, hi, **kw)

    monkeypatch.setattr(Axes, "fill_between", record)
    write_report(load_sweep(sweep), tmp_path / "r", FigureOptions(band=band))
    # every band but the entropy sum's (which may be negative) is of a non-negative value
    kept = [lo for ax, lo in drawn if not ax.figure.get_suptitle().startswith("Entropy")]
    assert kept and all(v >= 0 for lo in kept for v in lo)
    # the std band itself would have crossed zero here: the clipping is what held it
    assert centre_and_band([0.01, 2.0, 0.02], "std")[1] < 0


def test_ticks_come_from_every_group_and_legends_hold_long_labels(sweep, tmp_path,
                                                                   monkeypatch):
    from matplotlib.axes import Axes

    ticks = []
    real = Axes.set_xticks

    def record(self, positions, labels=None, **kw):
        ticks.append(list(labels or []))
        return real(self, positions, labels, **kw)

    monkeypatch.setattr(Axes, "set_xticks", record)
    write_report(load_sweep(sweep), tmp_path / "short", FigureOptions())
    assert ["10", "12", "20", "24", "30"] in ticks  # both groups' sample counts
    # a long setting in a label: the legend grows the figure instead of being cut off
    for seed in range(2):
        _run(sweep, f"c_seed{seed}", "gamma", seed, [10, 20, 30], [0.3, 0.2, 0.1],
             extra={"a_setting_with_a_very_long_name_indeed": "and a long value " * 3})
    write_report(load_sweep(sweep), tmp_path / "long", FigureOptions())
    from PIL import Image

    short = Image.open(tmp_path / "short" / "onestep_rmse.png").size
    long = Image.open(tmp_path / "long" / "onestep_rmse.png").size
    assert long[1] > short[1] or long[0] > short[0]


def test_labels_and_report_leave_out_derived_settings_and_use_pretty_names(sweep, tmp_path):
    _run(sweep, "d_seed0", "delta", 0, [10, 20, 30], [0.3, 0.2, 0.1])  # one seed only
    sw = load_sweep(sweep)
    labels = [g.label for g in sw.groups["toy"]]
    # velocity_limit differs by seed but is derived: it names no group
    assert labels == ["alpha (n_iter=3)", "beta (n_iter=2)", "delta (n_iter=3)"]
    write_report(sw, tmp_path / "r", FigureOptions())
    text = (tmp_path / "r" / "report.md").read_text()
    assert "system.velocity_limit.a" in text  # listed once in report.md instead
    assert "| group | seeds | iteration (samples) | y | ẏ |" in text
    single = [row for row in text.splitlines() if row.startswith("| delta")]
    assert single and all("±" not in row for row in single)  # one run: no spread shown
    assert "over 1 seeds" not in text and "1 seeds" not in text


def test_paths_break_where_an_angle_wraps():
    from glx.report.trajectories import broken_at_wraps

    lo, hi = np.array([-20.0, -np.pi]), np.array([20.0, np.pi])
    q = np.array([[0.0, 3.0], [0.1, 3.1], [0.2, -3.1], [0.3, -3.0], [np.nan, np.nan]])
    out = broken_at_wraps(q, lo, hi)
    assert out.shape == (5, 2) and np.isnan(out[2]).all()  # NaN between 3.1 and -3.1
    np.testing.assert_array_equal(out[[0, 1, 3, 4]], q[:4])
    smooth = np.array([[0.0, 0.0], [5.0, 1.0], [10.0, 2.0]])  # fast, but no wrap
    np.testing.assert_array_equal(broken_at_wraps(smooth, lo, hi), smooth)


def test_the_report_draws_each_methods_paths(small_cfg, tmp_path):
    """trajectories.png from real runs' paths.npz, and the reached-target table."""
    from glx.run import run

    for method in ("random", "iglob"):
        run(small_cfg(f"method={method}"), output_dir=tmp_path / "runs" / method)
    written = write_report(load_sweep(tmp_path / "runs"), tmp_path / "report")
    assert (tmp_path / "report" / "trajectories.png") in written
    assert (tmp_path / "report" / "trajectories.png").stat().st_size > 10_000
    text = (tmp_path / "report" / "report.md").read_text()
    assert "trajectories.png" in text and "0.25" in text  # the figure and the reach shares


def test_a_closed_loop_runs_paths_show_each_replan(small_cfg, tmp_path, monkeypatch):
    """Every re-plan of the drawn iteration is a line of its own, from the observed state
    it was made at."""
    import glx.report.trajectories as tr
    from glx.outputs import RunDir
    from glx.run import run

    run(small_cfg("method=sepa", "n_iter=1", "execution.replan_every=5"),
        output_dir=tmp_path / "runs" / "sepa")
    figures = []
    real_save = tr.save
    monkeypatch.setattr(tr, "save", lambda plt, fig, *a: figures.append(fig) or
                        real_save(plt, fig, *a))
    write_report(load_sweep(tmp_path / "runs"), tmp_path / "report")
    lines = [ln for ax in figures[0].axes for ln in ax.get_lines()
             if ln.get_label() == "re-planned"]
    paths = RunDir(tmp_path / "runs" / "sepa").trajectories()
    assert len(lines) == len(paths.replan_step) >= 2
    desc = json.loads((tmp_path / "runs" / "sepa" / "run.json").read_text())
    pair = [desc["box_names"].index(n) for n in desc["projection"][:2]]  # y, theta
    start = np.asarray(paths.replan_start[0])[pair]
    # the line starts at the observed state, through features and back (the angle's
    # sine and cosine to atan2): within a few ulps of pi
    np.testing.assert_allclose(np.asarray(lines[0].get_xydata())[0], start, rtol=0,
                               atol=4 * np.spacing(np.pi))
