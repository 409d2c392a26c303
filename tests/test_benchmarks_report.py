"""docs/benchmarks.md is what benchmarks/make_report.py renders from docs/benchmarks.json, and
it has a section for every benchmark in benchmarks/ (structure, not timings)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _make_report():
    spec = importlib.util.spec_from_file_location("make_report",
                                                  ROOT / "benchmarks" / "make_report.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REPORT = _make_report()


def test_the_page_is_rendered_from_the_stored_json():
    doc = json.loads(REPORT.JSON_PATH.read_text())
    assert REPORT.PAGE_PATH.read_text() == REPORT.render(doc) + "\n", (
        "docs/benchmarks.md was edited by hand or not re-rendered: run "
        "`python benchmarks/make_report.py --render-only`")


def test_every_benchmark_has_a_section():
    doc = json.loads(REPORT.JSON_PATH.read_text())
    assert [s["benchmark"] for s in doc["benchmarks"]] == REPORT.benchmark_names(), (
        "a benchmark was added or removed: run `python benchmarks/make_report.py --only NAME`")


def test_a_failed_or_missing_benchmark_is_reported_not_dropped():
    section = {"benchmark": "bench_x.py", "command": "python benchmarks/bench_x.py --quick",
               "status": "failed (exit 2)", "error": "unrecognized arguments: --json",
               "rows": [], "measured": "-", "seconds": 0.5, "load_before": [1.0, 2.0, 3.0],
               "load_after": [1.5, 2.0, 3.0]}
    ok = {**section, "benchmark": "bench_y.py", "status": "ok", "error": "",
          "rows": [{"figure": "a | b", "now": "1 ms", "baseline": ""}]}
    doc = {"generated": "now", "baseline_root": "", "benchmarks": [section, ok],
           "machine": {"cpu_count": 2, "python": "3.11", "system": "Linux x86_64"}}
    page = REPORT.render(doc)
    assert "## bench_x.py" in page and "Status: failed (exit 2): `unrecognized" in page
    assert "before 1.00 / 2.00 / 3.00, after 1.50 / 2.00 / 3.00" in page
    assert "| a \\| b | 1 ms | - |" in page
    assert page.index("## bench_x.py") < page.index("## bench_y.py")
