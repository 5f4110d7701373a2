"""The quick modes of the small benchmarks run and print their figures (no timing is asserted)."""
import re
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def test_schema_benchmark_quick_prints_every_figure():
    out = subprocess.run([sys.executable, str(BENCHMARKS / "schema.py"), "--quick"], capture_output=True,
                         text=True, timeout=120, check=True).stdout
    assert out.startswith("CPython ") and sys.executable in out.splitlines()[0]
    for label in ("(a) dict-only decision", "(b) decision through objects(state)",
                  "added by the object API", "added per block"):
        line = next(line for line in out.splitlines() if label in line)
        assert re.search(r"-?\d+\.\d{3} us", line), line
    assert re.search(r"target <= 1\.5 us: (met|NOT met)", out)


def test_linear_policy_benchmark_quick_times_every_stored_feature_map():
    out = subprocess.run([sys.executable, str(BENCHMARKS / "linear_policy.py"), "--quick"], capture_output=True,
                         text=True, timeout=300, check=True).stdout
    rows = [line.split() for line in out.splitlines()[2:]]
    assert {r[0] for r in rows} >= {"halfcheetah", "hopper", "invertedpendulum", "ant"}
    for r in rows:
        assert re.fullmatch(r"\d+x14", r[1]) and r[-1].endswith("x") and float(r[-1][:-1]) > 0, r
