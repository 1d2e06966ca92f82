"""The ATP process figures of docs/results/macro.md: examples/atp_squeeze.py on the
shipped paper-resolution table (full 10 × 10 window), its summary as this benchmark's
result.

    .venv/bin/python bench/atp_process.py

Writes bench/results/atp/ (summary.json, window_*.h5, window.png, pass.png) and
bench/results/atp_process.json.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

from _common import RESULTS, finish, machine, peak_rss_mb

ROOT = Path(__file__).resolve().parents[1]
t0 = time.perf_counter()
out = RESULTS / "atp"
subprocess.run([sys.executable, str(ROOT / "examples" / "atp_squeeze.py"), "--out", str(out)], check=True)
summary = json.loads((out / "summary.json").read_text())
finish("atp_process", {"wall_s": time.perf_counter() - t0, "peak_rss_mb": peak_rss_mb(),
                       "command": "examples/atp_squeeze.py --out bench/results/atp", **summary, "machine": machine()})
