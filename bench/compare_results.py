"""Compare the benchmark results in bench/results/ with those of a git revision: every
number but the timings and the machine's, in the JSON figures and the HDF5 result
files, as the largest relative difference per file.

    .venv/bin/python bench/compare_results.py --base REV [--rerun DIR] [--out NAME]

Used to show that a change that should not change the numbers (a refactoring) does not:
re-run the benchmarks, then compare with the revision before the change. A number is
"timing" if its key (or a key above it) names a time, a rate of work or a memory size
(``wall``, ``_s``, ``time``, ``rss``, ``mb``, ``speed``, ``per_s``, ``over_floor``),
or the machine, the versions or a provenance record. Both files must hold the same keys
and shapes; a key in one only is reported. Writes ``bench/results/NAME.json``
(default ``compare_results``) and prints the same object as its last line.

``--rerun DIR``: a checkout of REV (``git worktree add --detach DIR REV``) in which some
benchmarks were run again on REV's code. A result committed at REV can be older than
REV's code (a benchmark not re-run after a later change); for every file that DIR holds
and that differs from the committed one, the comparison is made against DIR's (the same
code, run again), and the file's entry also gives the difference to the committed one
(``committed_max_rel_diff``) and says which base it used (``base``).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
TIMING = re.compile(r"(wall|_s$|_s_|^s$|time|rss|_mb|speed|per_s|over_floor|machine|version|provenance|"
                    r"peak_memory|hours|cores|meshed_ahead|date|host|merged)", re.I)


def _git_bytes(rev: str, rel: str) -> bytes | None:
    p = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{rel}"], capture_output=True)
    return p.stdout if p.returncode == 0 else None


def _numbers(obj, path=""):
    """{path: float array} for every numeric leaf of a JSON object, timings left out."""
    out = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            if TIMING.search(str(k)):
                continue
            out.update(_numbers(v, f"{path}.{k}" if path else str(k)))
    elif isinstance(obj, list):
        if obj and all(isinstance(x, (int, float)) and not isinstance(x, bool) or x is None for x in obj):
            out[path] = np.array([np.nan if x is None else x for x in obj], dtype=float)
        else:
            for i, v in enumerate(obj):
                out.update(_numbers(v, f"{path}[{i}]"))
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        out[path] = np.array([obj], dtype=float)
    return out


def _h5_numbers(data: bytes):
    import h5py

    out = {}
    with h5py.File(io.BytesIO(data), "r") as h:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "biuf" and not TIMING.search(name):
                out[name] = np.asarray(obj[()], dtype=float).ravel()
        h.visititems(visit)
        for k, v in h.attrs.items():  # JSON metadata attributes: their numbers too
            if TIMING.search(k) or k == "content_sha256":
                continue
            if isinstance(v, (bytes, str)):
                try:
                    out.update({f"@{k}.{p}": a for p, a in _numbers(json.loads(v)).items()})
                except (ValueError, TypeError):
                    pass
            elif np.asarray(v).dtype.kind in "biuf":
                out[f"@{k}"] = np.asarray(v, dtype=float).ravel()
    return out


def _diff(a: dict, b: dict) -> dict:
    only = sorted(set(a) ^ set(b))
    worst, where = 0.0, None
    for k in sorted(set(a) & set(b)):
        x, y = a[k], b[k]
        if x.shape != y.shape:
            only.append(f"{k} (shape {x.shape} against {y.shape})")
            continue
        same_nan = np.isnan(x) & np.isnan(y)
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = np.where(same_nan | (x == y), 0.0, np.abs(x - y) / np.maximum(np.abs(x), np.abs(y)))
        m = float(np.nanmax(rel)) if rel.size else 0.0
        if not math.isfinite(m):
            m = math.inf
        if m > worst:
            worst, where = m, k
    return {"max_rel_diff": worst, "where": where, "numbers": len(set(a) & set(b)), "only_in_one": only}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the git revision to compare with")
    ap.add_argument("--rerun", default=None, help="a checkout of the base revision with benchmarks run again")
    ap.add_argument("--out", default="compare_results")
    args = ap.parse_args()
    rerun = Path(args.rerun).resolve() if args.rerun else None
    if rerun is not None and not (rerun / "bench" / "results").is_dir():
        ap.error(f"--rerun {args.rerun}: no bench/results folder there (a checkout of {args.base} is needed)")
    t0 = time.perf_counter()
    files = {}
    for p in sorted(RESULTS.rglob("*")):
        if p.suffix not in (".json", ".h5") or p.stem == args.out:
            continue
        rel = str(p.relative_to(ROOT))
        old = _git_bytes(args.base, rel)
        if old is None:
            files[rel] = {"status": "new (not in the base revision)"}
            continue
        read = (lambda data: _numbers(json.loads(data))) if p.suffix == ".json" else _h5_numbers
        b = read(p.read_bytes())
        again = rerun / rel if rerun is not None else None
        if again is not None and again.is_file() and again.read_bytes() != old:
            files[rel] = _diff(read(again.read_bytes()), b)
            files[rel]["base"] = f"{args.base}, run again"
            files[rel]["committed_max_rel_diff"] = _diff(read(old), b)["max_rel_diff"]
        else:
            files[rel] = _diff(read(old), b)
            files[rel]["base"] = f"{args.base}, committed"
        f = files[rel]
        print(f"{rel}: {f['numbers']} numbers, largest relative difference {f['max_rel_diff']:.3g}"
              + (f" ({f['where']})" if f["where"] else "") + (f"; in one only: {f['only_in_one']}" if f["only_in_one"]
                                                                else ""), flush=True)
    compared = [f for f in files.values() if "max_rel_diff" in f]
    summary = {"bench": args.out, "base": args.base, "rerun": sorted(k for k, f in files.items()
                                                                      if f.get("base", "").endswith("again")),
               "wall_s": time.perf_counter() - t0,
               "files_compared": len(compared),
               "max_rel_diff": max((f["max_rel_diff"] for f in compared), default=0.0),
               "identical_files": sum(f["max_rel_diff"] == 0.0 and not f["only_in_one"] for f in compared),
               "files": files}
    out = RESULTS / f"{args.out}.json"
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=1) + "\n")
    tmp.replace(out)
    print(json.dumps({k: v for k, v in summary.items() if k != "files"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
