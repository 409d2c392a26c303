"""The project's own documents: no link leaves the repository, and docs/model.md quotes the
figures the code computes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.kinematics import PRESETS, DesignError, solve

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", ROOT / "meshes" / "README.md", *sorted((ROOT / "docs").glob(
    "**/*.md"))]
MODEL = ROOT / "docs" / "model.md"
#: The lab's own server, which the README tells a reader to open: not outside the repository.
LOCAL_URL = re.compile(r"https?://(127\.0\.0\.1|localhost)(:\d+)?(/\S*)?$")


def links(text: str) -> list[str]:
    """Markdown link targets, bare URLs, and backticked paths that climb out (`../x`)."""
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    urls = [u.rstrip(".,;:") for u in
            re.findall(r"(?<![\w(])(?:https?|ftp)://[^\s)`>\]]+", text)]
    climbing = re.findall(r"`(\.\./[^`]*)`", text)
    return targets + [u for u in urls if u not in targets] + climbing


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_link_leaves_the_repository(document):
    for target in links(document.read_text()):
        if re.match(r"[a-z]+:", target):
            assert LOCAL_URL.match(target), f"{target} points outside the repository"
            continue
        path = (document.parent / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT), f"{target} points outside the repository"
        assert path.exists(), f"{target} does not exist"


def test_the_link_check_sees_outside_links():
    text = "See `../shared/design/KINEMATICS.md` and [x](https://example.org/a) or " \
           "https://cdn.example.com/b, but http://127.0.0.1:8000/ is the lab."
    assert links(text) == ["https://example.org/a", "https://cdn.example.com/b",
                           "http://127.0.0.1:8000/", "../shared/design/KINEMATICS.md"]


def test_the_readme_links_the_model():
    assert "](docs/model.md)" in (ROOT / "README.md").read_text()


def test_model_leaves_forces_to_the_readme():
    text = MODEL.read_text()
    forces = text[text.index("\n## Forces\n"):]
    assert '"Will it fly?"' in forces


def preset_rows() -> list[tuple[str, str, str, str]]:
    """(preset, peak-to-peak, strokes, trail) of the preset table in docs/model.md."""
    text = MODEL.read_text()
    table = text[text.index("| preset | peak-to-peak |"):].split("\n\n")[0]
    cells = [[c.strip() for c in row.split("|")[1:5]] for row in table.splitlines()[2:]]
    return [(name.strip("`"), pp, strokes, trail) for name, pp, strokes, trail in cells]


def test_the_preset_table_lists_every_preset():
    assert [row[0] for row in preset_rows()] == list(PRESETS)


@pytest.mark.parametrize("name, pp, strokes, trail", preset_rows())
def test_the_preset_table_quotes_the_solver(name, pp, strokes, trail):
    try:
        s = solve(PRESETS[name]).summary
    except DesignError:
        assert pp == strokes == trail == ""
        return
    assert pp == f"{s.flap_pp_deg:.3f} deg"
    assert strokes == f"{100 * s.upstroke_fraction:.1f} / {100 * s.downstroke_fraction:.1f} %"
    assert trail == s.trail_shape


def test_the_model_quotes_the_prototype():
    s = solve(PRESETS["paper-prototype"]).summary
    text = " ".join(MODEL.read_text().split())
    assert f"-{s.flap_max_deg:.3f} to +{s.flap_max_deg:.3f} deg" in text
    assert f"{s.lever_tip_speed_max_m_s:.3f} m/s (lever) and {s.wing_tip_speed_max_m_s:.3f} " \
           "m/s (wing)" in text
    c1, c2, c3 = s.slide_stroke_mm
    assert f"slide strokes c1 {c1:.3f}, c2 {c2:.3f}, c3 {c3:.3f} mm" in text
