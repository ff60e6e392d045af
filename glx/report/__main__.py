"""``python -m glx.report SWEEP_DIR [--out DIR] [--mark ITERATION:TEXT] ...``"""

from __future__ import annotations

import argparse
from pathlib import Path

from glx.report import __doc__ as DOC
from glx.report.document import jobs_section, write_report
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
    for path in write_report(sweep, args.out or args.sweep_dir, opts, plots=not args.no_plots):
        print(f"wrote {path}")
    print("\n".join(jobs_section(sweep, None)))


if __name__ == "__main__":
    main()
