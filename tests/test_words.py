"""User-visible words name parameters as their sliders do, from one map (issue 19 point 5):
the core's `parameter_words`; no second map elsewhere, no code names in synthesis sentences,
the API schema names the default room's design, docstrings cite files that exist."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.forces import solve_forces
from app.forces.synthesis import LIFT_PARAMETERS, synthesize_lift
from app.kinematics import PRESETS, DesignError, parameter_label, parameter_words
from app.kinematics.analysis import SYNTHESIS_PARAMETERS, synthesize
from app.kinematics.design import WORDS, parameter_names
from app.rooms import Room
from app.viewer.forcetext import headline
from app.web import create_app

ROOT = Path(__file__).resolve().parents[1]
CODE_NAME = re.compile(r"\b[a-z0-9]+_[a-z0-9_]+\b")


def code_names_in(text: str) -> list[str]:
    return [w for w in CODE_NAME.findall(text) if w in parameter_names()]


def test_the_sliders_and_the_sentences_use_the_same_words():
    for name in parameter_names():
        assert parameter_label(name).startswith(parameter_words(name))


def test_no_second_map_of_parameter_words_in_the_app():
    """The words of the one map appear as a string literal in no other module of app/."""
    own = ROOT / "app" / "kinematics" / "design.py"
    for path in (ROOT / "app").rglob("*.py"):
        if path == own:
            continue
        text = path.read_text()
        for name in WORDS:
            assert f'"{name}": "' not in text, (path, name)      # a dict of name -> words
        for name in parameter_names():
            assert not re.search(rf'"{name}":\s*"{re.escape(parameter_words(name))}"', text), \
                (path, name)


@pytest.mark.parametrize("target", [0.1, 25.0, 170.0, 179.0])
@pytest.mark.parametrize("parameter", SYNTHESIS_PARAMETERS)
def test_amplitude_synthesis_speaks_in_words(parameter, target):
    design = PRESETS["paper-prototype"].replace(stroke_limit_mm=0.1)
    try:
        synthesize(design, target, parameter)
    except DesignError as err:
        assert code_names_in(err.message) == [], err.message
        assert parameter_words(parameter) in err.message, err.message
    with pytest.raises(DesignError) as caught:
        synthesize(design, target, "wing_span_mm")
    message = caught.value.message.replace("'wing_span_mm'", "")    # what was asked, quoted
    assert code_names_in(message) == [] and "rod length or the crank radius" in message


@pytest.mark.parametrize("target", [1.0, 50.0])
@pytest.mark.parametrize("parameter", LIFT_PARAMETERS)
def test_lift_synthesis_speaks_in_words(parameter, target):
    try:
        proposal = synthesize_lift(PRESETS["paper-prototype"], target, parameter, samples=90)
    except DesignError as err:
        assert code_names_in(err.message) == [], err.message
        return
    assert code_names_in(proposal.note) == [], proposal.note
    assert proposal.note == "" or parameter_words(parameter) in proposal.note.lower()


def test_the_lift_panel_speaks_in_words():
    design = PRESETS["paper-prototype"]
    hover = (synthesize_lift(design, 1.0, "crank_hz", samples=90),
             synthesize_lift(design, 1.0, "rod_length_mm", samples=90))
    text = headline(solve_forces(design, 90), hover)
    assert "Crank frequency" in text or "crank frequency" in text
    assert code_names_in(text) == [], text


def test_the_api_schema_names_a_rooms_design_not_what_every_browser_shows():
    with TestClient(create_app(Room(PRESETS["paper-prototype"], samples=32)),
                    base_url="http://127.0.0.1") as client:
        schema = client.get("/openapi.json").text
    assert "what every browser shows" not in schema
    assert "the default room's design" in schema


def test_docstrings_cite_files_of_the_repository():
    cited = re.compile(r"\b([A-Za-z_/.-]*[A-Z][A-Za-z_]*\.md)\b")
    for folder in ("app", "benchmarks", "static"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix not in (".py", ".js", ".html", ".css"):
                continue
            for name in cited.findall(path.read_text()):
                assert (ROOT / name).exists() or (ROOT / "docs" / Path(name).name).exists(), \
                    (path, name)
