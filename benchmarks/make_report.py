"""Regenerate docs/benchmarks.md: run every benchmark in benchmarks/ with `--quick --json`.

    python benchmarks/make_report.py [--baseline-root DIR] [--only bench_x.py ...]
                                     [--timeout S] [--render-only]

Each `benchmarks/bench_*.py` runs in a subprocess of its own, one after another, with this
checkout's `app` (`PYTHONPATH`), `--quick --json FILE` and, given `--baseline-root`, that
option too (the same figures measured on that checkout in the same run: e.g. /work/base, the
landed main). The load average is read before and after each. Every benchmark found has a
section in the report: one that fails, times out or writes no JSON is reported as such, with
the last line it printed, never left out.

The collected JSON is kept in docs/benchmarks.json and docs/benchmarks.md is rendered from it
alone (`render`), so a test can check that the page is what this script makes of that file.
`--only` runs just the named benchmarks and keeps the others' stored sections (each section
says when and with which command it was measured); `--render-only` re-renders the page.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
JSON_PATH = ROOT / "docs" / "benchmarks.json"
PAGE_PATH = ROOT / "docs" / "benchmarks.md"
DEFAULT_TIMEOUT_S = 600.0


def benchmark_names() -> list[str]:
    """Every benchmark script of benchmarks/, in name order."""
    return sorted(p.name for p in HERE.glob("bench_*.py"))


def run_one(name: str, baseline_root: Path | None, timeout_s: float) -> dict:
    """Run one benchmark with --quick --json; its section of the report (never raises)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rows.json"
        argv = [f"benchmarks/{name}", "--quick", "--json", str(out)]
        if baseline_root is not None:
            argv += ["--baseline-root", str(baseline_root)]
        command = "python " + " ".join(a if a != str(out) else "FILE" for a in argv)
        section = {"benchmark": name, "command": command, "status": "ok", "error": "",
                   "load_before": list(os.getloadavg()), "rows": [],
                   "measured": _now()}
        print(f"== {name}: {command}", flush=True)
        start = time.monotonic()
        try:
            proc = subprocess.run([sys.executable, *argv], cwd=ROOT, timeout=timeout_s,
                                  env={**os.environ, "PYTHONPATH": str(ROOT)},
                                  capture_output=True, text=True)
        except subprocess.TimeoutExpired as err:
            section.update(status=f"timed out after {timeout_s:.0f} s",
                           error=_last_line(err.stderr or err.stdout))
        else:
            sys.stdout.write(proc.stdout)
            if proc.returncode != 0:
                section.update(status=f"failed (exit {proc.returncode})",
                               error=_last_line(proc.stderr or proc.stdout))
            elif not out.exists():
                section.update(status="wrote no JSON (does it take --json?)",
                               error=_last_line(proc.stderr or proc.stdout))
            else:
                written = json.loads(out.read_text())
                section["rows"] = [{k: str(r.get(k, "")) for k in ("figure", "now", "baseline")}
                                   for r in written.get("rows", [])]
                if not section["rows"]:
                    section["status"] = "wrote no rows"
        section["error"] = section["error"].replace(str(out), "FILE")
        section["seconds"] = round(time.monotonic() - start, 1)
        section["load_after"] = list(os.getloadavg())
        print(f"   {section['status']} in {section['seconds']} s", flush=True)
        return section


def _last_line(text) -> str:
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    lines = [line.strip() for line in (text or "").splitlines() if line.strip()]
    return lines[-1][:300] if lines else ""


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def machine() -> dict:
    return {"cpu_count": os.cpu_count(), "python": platform.python_version(),
            "system": f"{platform.system()} {platform.machine()}"}


def render(doc: dict) -> str:
    """The Markdown page of a collected report (a pure function of `doc`)."""
    m = doc["machine"]
    base = doc.get("baseline_root") or ""
    if base and doc.get("baseline_commit"):
        base += f" (commit {doc['baseline_commit']})"
    tree = f" on commit {doc['commit']}" if doc.get("commit") else ""
    lines = [
        "# Benchmarks",
        "",
        "Generated" + tree + " by `python benchmarks/make_report.py"
        + (f" --baseline-root {doc['baseline_root']}" if base else "") + "` (do not edit by "
        "hand: run it again). Each benchmark ran with `--quick`; every figure stands beside "
        "its baseline measured in the same run: "
        + (f"the same figure on the checkout at `{base}`" if base else
           "each figure's natural baseline (the bare law for a solve, the idle server for a "
           "latency)") + ". Medians and p95 are quoted; the machine is shared, so compare "
        "each figure with its baseline rather than across runs.",
        "",
        f"Machine: {m['cpu_count']} CPUs, {m['system']}, Python {m['python']}; report "
        f"generated {doc['generated']}.",
        "",
    ]
    for s in doc["benchmarks"]:
        lines += [f"## {s['benchmark']}", "",
                  f"Command: `{s['command']}`  ",
                  f"Measured {s['measured']} in {s['seconds']} s; load average (1 / 5 / 15 min) "
                  f"before {_load(s['load_before'])}, after {_load(s['load_after'])}.  ",
                  f"Status: {s['status']}" + (f": `{s['error']}`" if s["error"] else ""), ""]
        if s["rows"]:
            lines += ["| Figure | Now | Baseline (same run) |", "| --- | --- | --- |"]
            lines += [f"| {_cell(r['figure'])} | {_cell(r['now'])} | "
                      f"{_cell(r['baseline']) or '-'} |" for r in s["rows"]]
            lines.append("")
    return "\n".join(lines)


def _load(values) -> str:
    return " / ".join(f"{v:.2f}" for v in values)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def git_commit(tree: Path | None) -> str:
    """The short commit a checkout is at ("" where it is not a git checkout)."""
    try:
        out = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def collect(names: list[str], baseline_root: Path | None, timeout_s: float,
            previous: dict | None) -> dict:
    """The report: the named benchmarks run now, the other ones found kept from `previous`
    (or reported as not run)."""
    kept = {s["benchmark"]: s for s in (previous or {}).get("benchmarks", [])}
    sections = []
    for name in benchmark_names():
        if name in names:
            sections.append(run_one(name, baseline_root, timeout_s))
        else:
            sections.append(kept.get(name) or {
                "benchmark": name, "command": f"python benchmarks/{name} --quick --json FILE",
                "status": "not run yet", "error": "", "rows": [], "measured": "-",
                "seconds": 0, "load_before": [0, 0, 0], "load_after": [0, 0, 0]})
    return {"generated": _now(), "machine": machine(), "commit": git_commit(ROOT),
            "baseline_root": str(baseline_root) if baseline_root else "",
            "baseline_commit": git_commit(baseline_root) if baseline_root else "",
            "benchmarks": sections}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-root", type=Path,
                        help="checkout to measure the same figures on in the same run")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these benchmarks")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                        help="seconds per benchmark")
    parser.add_argument("--render-only", action="store_true",
                        help="render docs/benchmarks.md from docs/benchmarks.json")
    args = parser.parse_args()
    previous = json.loads(JSON_PATH.read_text()) if JSON_PATH.exists() else None
    if args.render_only:
        if previous is None:
            parser.error(f"{JSON_PATH} does not exist yet")
        doc = previous
    else:
        unknown = set(args.only or ()) - set(benchmark_names())
        if unknown:
            parser.error(f"no such benchmark: {', '.join(sorted(unknown))}")
        doc = collect(args.only or benchmark_names(), args.baseline_root, args.timeout,
                      previous)
        JSON_PATH.write_text(json.dumps(doc, indent=1) + "\n")
    PAGE_PATH.write_text(render(doc) + "\n")
    print(f"wrote {PAGE_PATH.relative_to(ROOT)} ({len(doc['benchmarks'])} benchmarks)")


if __name__ == "__main__":
    main()
