"""The command line: summaries, rejections, exports, preset list."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from app.cli import main
from app.kinematics import PRESETS, solve


def test_module_entry_point_prints_the_prototype_summary():
    out = subprocess.run([sys.executable, "-m", "app", "solve", "--preset", "paper-prototype"],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert "peak-to-peak 17.945 deg" in out and "leaf" in out


def test_solve_loads_neither_viser_nor_trimesh():
    """`flaplab solve` is a document command: the 3D libraries stay unloaded (quick start)."""
    script = ("import sys\nfrom app.cli import main\nassert main(['solve']) == 0\n"
              "print(sorted({'viser', 'trimesh', 'fastapi', 'uvicorn'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    assert out.splitlines()[-1] == "[]"


def test_set_changes_a_parameter(capsys):
    assert main(["solve", "--set", "crank_radius_mm=2.0"]) == 0
    expected = solve(PRESETS["paper-prototype"].replace(crank_radius_mm=2.0)).summary
    assert f"peak-to-peak {expected.flap_pp_deg:.3f} deg" in capsys.readouterr().out


def test_rejection_prints_reason_and_exits_2(capsys):
    assert main(["solve", "--preset", "table-1-literal"]) == 2
    err = capsys.readouterr().err
    assert "no-flapping" in err and "Table 1" in err


@pytest.mark.parametrize("item", ["crank_radius_mm=abc", "nope=1", "branch=2", "reading"])
def test_bad_set_is_a_named_error(item, capsys):
    assert main(["solve", "--set", item]) == 2
    assert "invalid-parameter" in capsys.readouterr().err


def test_numeric_method_and_exports(tmp_path, capsys):
    csv_path, json_path = tmp_path / "c.csv", tmp_path / "c.json"
    assert main(["solve", "--method", "numeric", "--samples", "72", "--csv", str(csv_path),
                 "--json", str(json_path)]) == 0
    assert "numeric" in capsys.readouterr().out
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) == 72
    closed = solve(PRESETS["paper-prototype"], 72)
    flap = np.array([float(r["flap_deg"]) for r in rows])
    assert np.abs(flap - closed.flap_deg).max() < 1e-9
    doc = json.loads(json_path.read_text())
    assert doc["summary"]["flap_pp_deg"] == pytest.approx(17.945, abs=5e-4)
    assert len(doc["arrays"]["wing_tip_mm"]) == 72 and set(doc["joint_axes"]) == {
        "crank", "c1", "c2", "c3"}


def test_presets_lists_every_preset(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in PRESETS)


def test_set_says_the_preset_was_modified(capsys):
    assert main(["solve", "--preset", "figure-eight", "--set", "wing_span_mm=40"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "figure-eight modified by --set (wing span 40 mm)" in first
    assert main(["solve", "--preset", "figure-eight"]) == 0
    assert "modified" not in capsys.readouterr().out
