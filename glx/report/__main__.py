"""``python -m glx.report SWEEP_DIR [--out DIR] [--mark ITERATION:TEXT] ...``"""

from __future__ import annotations

import argparse
from pathlib import Path

from glx.report import __doc__ as DOC
from glx.report.document import PathsChoice, jobs_section, write_report
from glx.report.figures import BANDS, FORMATS, FigureOptions
from glx.report.sweep import load_sweep


def _mark(text: str) -> tuple[int, str]:
    iteration, _, label = text.partition(":")
    if not iteration.isdigit() or not label:
        raise argparse.ArgumentTypeError(f"--mark {text!r}: expected ITERATION:TEXT, "
                                         "e.g. 4:the paper's Info stops")
    return int(iteration), label


def _formats(text: str) -> tuple[str, ...]:
    formats = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise argparse.ArgumentTypeError(f"--format {text!r}: give one or more of "
                                         f"{','.join(FORMATS)}, comma-separated")
    return formats


def _paths(text: str) -> tuple[int | None, int | None]:
    seed, _, iteration = text.partition(":")
    try:
        return (int(seed) if seed else None), (int(iteration) if iteration else None)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--paths {text!r}: expected SEED:ITERATION, e.g. "
                                         "0:1 (either may be left empty)") from None


def _projection(text: str) -> tuple[str, str]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(f"--projection {text!r}: expected two box "
                                         "coordinates, e.g. y,theta")
    return parts[0], parts[1]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m glx.report",
                                     description=(DOC or "").split("\n\n")[0])
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="default: the sweep dir")
    parser.add_argument("--mark", type=_mark, default=None, metavar="ITERATION:TEXT",
                        help="a dotted line at this iteration in every figure")
    parser.add_argument("--format", type=_formats, default=("png",), metavar="FORMATS",
                        help=f"figure formats, comma-separated: {','.join(FORMATS)} "
                             "(default png)")
    parser.add_argument("--dpi", type=int, default=200, help="raster resolution (default 200)")
    parser.add_argument("--band", choices=BANDS, default="iqr",
                        help="iqr: median and quartiles (default); std: mean ± std; "
                             "sem: mean ± standard error")
    parser.add_argument("--paths", type=_paths, default=(None, None), metavar="SEED:ITERATION",
                        help="the seed and iteration the trajectory figure draws (default: "
                             "the smallest seed, iteration 1)")
    parser.add_argument("--projection", type=_projection, default=None, metavar="A,B",
                        help="two box coordinates for the trajectory figure (default: the "
                             "system's, e.g. y,theta for the cart-pole)")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir():
        parser.error(f"sweep_dir {args.sweep_dir} is not a directory")
    if args.dpi < 10:
        parser.error(f"--dpi must be >= 10, got {args.dpi}")
    sweep = load_sweep(args.sweep_dir)
    if not sweep.runs:
        parser.error(f"no runs (config.yaml) under {args.sweep_dir}")
    if not sweep.groups:
        print("\n".join(jobs_section(sweep, None)))
        parser.error(f"no complete run under {args.sweep_dir}")
    opts = FigureOptions(formats=args.format, dpi=args.dpi, band=args.band, mark=args.mark)
    choice = PathsChoice(*args.paths, projection=args.projection)
    try:
        written = write_report(sweep, args.out or args.sweep_dir, opts,
                               plots=not args.no_plots, paths=choice)
    except ValueError as err:  # e.g. a projection naming no box coordinate
        parser.error(str(err))
    for path in written:
        print(f"wrote {path}")
    print("\n".join(jobs_section(sweep, None)))


if __name__ == "__main__":
    main()
