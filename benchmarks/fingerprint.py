"""Do two checkouts compute the same numbers? Fingerprints of a fixed set of short runs.

    python benchmarks/fingerprint.py --out FP_AFTER  --write after.json
    python benchmarks/fingerprint.py --python BEFORE_VENV/bin/python \
        --out FP_BEFORE --write before.json
    python benchmarks/fingerprint.py --compare before.json after.json

Runs each case of ``CASES`` with ``python -m glx`` of ``--python`` (default: this
interpreter; for another checkout, the interpreter of a venv where that checkout is
installed — ``PYTHONPATH`` alone would mix its code with this install's ``conf/``),
then fingerprints it: every record of ``metrics.jsonl`` without what measures the
machine (phase times, planner run times, ``wall_s``, ``peak_rss_mb``) and a SHA-256 of
each array of ``data.npz``. ``--compare`` names every case and key that differ, so a
restructuring can show that it left the numbers bit for bit as they were.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from glx.outputs import DATA, MACHINE_KEYS, METRICS, is_complete

#: name -> overrides; every system, every method, the model options
CASES: dict[str, list[str]] = {
    **{f"cartpole_{m}": [f"method={m}", "n_iter=2"]
       for m in ("random", "sepa", "info", "glob", "iglob")},
    "cartpole_iglob_delta": ["method=iglob", "n_iter=2", "model.target=delta"],
    # N <= M throughout: the sparse GP is the exact GP (compare with cartpole_iglob)
    "cartpole_iglob_sgpr": ["method=iglob", "n_iter=2", "model=sgpr"],
    "cartpole_sepa_drop": ["method=sepa", "n_iter=1", "model.drop_invariant=true"],
    "cartpole_glob_botorch": ["method=glob", "n_iter=1", "model.fitter=botorch"],
    "reacher2_iglob": ["system=reacher2", "method=iglob", "n_iter=1"],
    "reacher2_info": ["system=reacher2", "method=info", "n_iter=1"],
    "reacher3_glob": ["system=reacher3", "method=glob", "n_iter=1"],
    "reacher3_sepa": ["system=reacher3", "method=sepa", "n_iter=1"],
    "dmc_pendulum_iglob": ["system=dmc", "system.task=pendulum/swingup", "method=iglob",
                           "n_iter=1"],
}
def _strip(value: Any) -> Any:
    """A record without the values that measure the machine (any key ending in time)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items()
                if k not in MACHINE_KEYS and not k.endswith("/time") and k != "runtime"}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def fingerprint(run_dir: Path) -> dict[str, Any]:
    """The run's records (machine values left out) and the SHA-256 of its data arrays."""
    lines = (run_dir / METRICS).read_text().splitlines()  # raw: every key, as written
    records = [_strip(json.loads(line)) for line in lines if line.strip()]
    with np.load(run_dir / DATA) as npz:
        data = {k: hashlib.sha256(np.ascontiguousarray(npz[k]).tobytes()).hexdigest()
                for k in sorted(npz.files)}
    return {"records": records, "data": data}


def run_cases(python: str, out: Path, names: list[str], extra: list[str]) -> dict[str, Any]:
    env = {**os.environ, "MUJOCO_GL": "disable"}
    result = {}
    for name in names:
        run_dir = out / name
        if not is_complete(run_dir):
            cmd = [python, "-m", "glx", *CASES[name], *extra, "seed=0", "progress=false",
                   f"hydra.run.dir={run_dir}"]
            proc = subprocess.run(cmd, cwd=out, env=env, capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"{name}: {' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
        result[name] = fingerprint(run_dir)
        print(f"{name}: {len(result[name]['records'])} records", flush=True)
    return result


def _diff(a: Any, b: Any, path: str, out: list[str], added: bool = False) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)) if not added else sorted(a):
            _diff(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{path}/{k}", out, added)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _diff(x, y, f"{path}[{i}]", out, added)
    elif a != b:
        out.append(f"{path}: {a!r} != {b!r}"[:300])


def compare(before: dict[str, Any], after: dict[str, Any], added: bool = False) -> list[str]:
    """Every difference between two fingerprint files, as ``case/key: a != b`` lines;
    with ``added``, keys that only ``after`` has (new record entries) are no difference."""
    out: list[str] = []
    for name in sorted(set(before) & set(after)):
        _diff(before[name], after[name], name, out, added)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--python", default=sys.executable,
                        help="the interpreter whose glx runs the cases (default: this one)")
    parser.add_argument("--out", type=Path, help="run dirs (reused where complete)")
    parser.add_argument("--write", type=Path, help="write the fingerprints here (JSON)")
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--extra", nargs="*", default=[],
                        help="overrides added to every case (e.g. an earlier default)")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    parser.add_argument("--allow-added", action="store_true",
                        help="with --compare: record keys only AFTER has are no difference")
    args = parser.parse_args()
    if args.compare:
        a, b = (json.loads(p.read_text()) for p in args.compare)
        diffs = compare(a, b, args.allow_added)
        what = "every value of BEFORE's records" if args.allow_added else "every record"
        print("\n".join(diffs) if diffs else
              f"identical: {len(set(a) & set(b))} cases, {what} and data array")
        sys.exit(1 if diffs else 0)
    if args.out is None or args.write is None:
        parser.error("--out and --write are needed to run the cases")
    args.out.mkdir(parents=True, exist_ok=True)
    result = run_cases(args.python, args.out.resolve(), args.cases, args.extra)
    args.write.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
