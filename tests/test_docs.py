"""The project's own documents: no link leaves the repository, and every figure they quote is
the one the code computes (docs/model.md's tables and prototype here; README.md,
docs/using.md and docs/architecture.md through `FACTS`, with every other number in their prose
named in `NOT_FIGURES`). Timings live only in the generated docs/benchmarks.md."""

from __future__ import annotations

import math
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
#: Placeholders for the reader's own host (RFC 2606's reserved names): not outside links.
EXAMPLE_URL = re.compile(r"https?://([\w-]+\.)*(example|example\.(org|com|net))(:\d+)?(/\S*)?$")


def links(text: str) -> list[str]:
    """Markdown link targets, bare URLs, and backticked paths that climb out (`../x`)."""
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    urls = [u.rstrip(".,;:") for u in
            re.findall(r"(?<![\w(])(?:https?|ftp)://[^\s)`>\]]+", text)]
    urls = [u for u in urls if not re.fullmatch(r"[a-z]+://", u)]    # "https://..." in a hint
    climbing = re.findall(r"`(\.\./[^`]*)`", text)
    return targets + [u for u in urls if u not in targets] + climbing


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_link_leaves_the_repository(document):
    for target in links(document.read_text()):
        if re.match(r"[a-z]+:", target):
            assert LOCAL_URL.match(target) or EXAMPLE_URL.match(target), \
                f"{target} points outside the repository"
            continue
        path = (document.parent / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT), f"{target} points outside the repository"
        assert path.exists(), f"{target} does not exist"


def test_example_hosts_are_placeholders_and_others_are_not():
    assert EXAMPLE_URL.match("https://lab.example.org/") and EXAMPLE_URL.match("http://lab.example/")
    assert not EXAMPLE_URL.match("https://example.org.evil.com/")
    assert not EXAMPLE_URL.match("https://cdn.jsdelivr.net/x")


def test_the_link_check_sees_outside_links():
    text = "See `../shared/design/KINEMATICS.md` and [x](https://example.org/a) or " \
           "https://cdn.example.com/b, but http://127.0.0.1:8000/ is the lab."
    assert links(text) == ["https://example.org/a", "https://cdn.example.com/b",
                           "http://127.0.0.1:8000/", "../shared/design/KINEMATICS.md"]


def test_the_readme_links_every_document():
    text = (ROOT / "README.md").read_text()
    for name in ("using", "model", "mechanisms", "architecture", "deploying", "security",
                 "benchmarks"):
        assert f"](docs/{name}.md)" in text, name


def test_the_readme_reads_in_five_minutes():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 130


def test_the_readme_test_command_sets_up_lints_and_runs_everything():
    """.ci/run reads this block; the workers' tests need nginx, the browser tests Chromium."""
    text = (ROOT / "README.md").read_text()
    block = text[text.index("<!-- test-command -->"):].split("```")[1]
    for word in ("apt-get install -y chromium nginx", "ruff check .", "-m pytest"):
        assert word in block, word
    assert "-m " not in block.split("-m pytest")[1], "the CI command runs the whole suite"
    assert 'pytest -m "not slow and not browser"' in text


def test_model_leaves_forces_to_using():
    text = MODEL.read_text()
    forces = text[text.index("\n## Forces\n"):]
    assert "](using.md#will-it-fly-forces)" in forces
    assert "\n## Will it fly? (forces)\n" in (ROOT / "docs" / "using.md").read_text()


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


# ---------------------------------------------------------------- every figure is computed


def _forces_facts() -> list[str]:
    from app.forces import solve_forces
    from app.forces.mass import mass_properties
    from app.forces.synthesis import synthesize_lift
    from app.parts import design_layout, wing_root_mm

    d = PRESETS["paper-prototype"]
    f = solve_forces(d)
    s, pp = f.summary, f.cycle.summary.flap_pp_deg
    root = float(wing_root_mm(design_layout(d))[0])
    membrane = d.wing_span_mm - root
    wing_mg = d.wing_areal_density_g_m2 * membrane * d.wing_chord_mm * 1e-3
    assert wing_mg == pytest.approx(s.wing_mass_mg, rel=1e-9)      # the plate is the wing
    assert s.body_mass_mg["frame"] == pytest.approx(mass_properties(d)["frame"].mass_kg * 1e6)
    hz, rod, crank = (synthesize_lift(d, 1.0, p) for p in
                      ("crank_hz", "rod_length_mm", "crank_radius_mm"))
    assert not hz.in_range and rod.design is None and not crank.in_range
    slide = re.search(r"slide ([\d.]+) mm", rod.note).group(1)
    r, m = s.peak_reaction_n, s.peak_moment_mn_m
    assert max(m.values()) < 0.2               # "bearing moments about 0.1 mN m": not quoted
    return [
        f"**{s.lift_to_weight:.3f}**: two wings make {s.mean_lift_mn:.2f} mN against "
        f"{s.weight_mn:.1f} mN for {d.vehicle_mass_g:g} g",
        f"peak {s.motor_torque_peak_mn_m:.4f} mN m, rms {s.motor_torque_rms_mn_m:.4f} mN m; "
        f"{100 * s.inertial_share:.0f} % of the peak is the wing's inertia",
        f"mean {s.motor_power_mean_mw:.2f} mW (all of it into the air), peak "
        f"{s.motor_power_peak_mw:.1f} mW",
        f"peak crank {1e3 * r['crank']:.2f}, c1 {1e3 * r['c1']:.2f}, c2 {1e3 * r['c2']:.2f}, "
        f"c3 {1e3 * r['c3']:.1f} mN",
        f"crank {s.body_mass_mg['crank']:.1f}, rod {s.body_mass_mg['rod']:.1f}, frame "
        f"{s.body_mass_mg['frame']:.1f} mg (the wing {s.wing_mass_mg:.1f} mg of it)",
        f"{1e3 * s.spring_stiffness_n_m_rad:.2f} mN m/rad about c3 would cancel the frame's "
        f"inertia at {d.crank_hz:g} Hz",
        f"`wing_span_mm` ({d.wing_span_mm:g} mm)",
        f"{root:.1f} mm out from the axis",
        f"the plate is {membrane:.1f} x {d.wing_chord_mm:g} mm: "
        f"{membrane * d.wing_chord_mm:.0f} mm^2 at {d.wing_areal_density_g_m2:g} g/m^2 is "
        f"{wing_mg:.1f} mg",
        f"about {hz.value:.0f} Hz at its {pp:.1f} deg",
        f"about {rod.flap_pp_deg:.0f} deg peak-to-peak at {d.crank_hz:g} Hz, from a rod of "
        f"{rod.value:.2f} mm (whose c2 would then slide {slide} mm, more than its "
        f"{d.stroke_limit_mm:g} mm) or a crank radius of {crank.value:.2f} mm",
        f"grow about {math.sqrt(1 / s.lift_to_weight):.1f} times",
        f"lifts about {100 * s.lift_to_weight:.0f} % of its weight",
        f"at {d.crank_hz:g} Hz and {pp:.0f} deg cannot carry {d.vehicle_mass_g:g} g",
        f"printed PLA ({d.part_density_g_cm3:g} g/cm^3",
        f"a flat plate of {d.wing_areal_density_g_m2:g} g/m^2",
        f"angle of attack of {s.angle_of_attack_deg + d.wing_pitch_deg:g} deg - `wing_pitch_deg`",
        f"sweeps only {s.stroke_arc_chords:.2f} chords (Re about "
        f"{round(s.reynolds_number, -2):.0f})",
    ]


def _lab_facts() -> list[str]:
    from app.cli import _parser
    from app.web.schemas import SWEEP_MAX_AXIS, SWEEP_MAX_CELLS

    a = _parser().parse_args([])
    return [
        f"`--max-rooms` rooms (default {a.max_rooms})",
        f"`--idle-minutes` (default {a.idle_minutes:g})",
        f"`--max-viewers-per-room` ({a.max_viewers_per_room}) pages in a room and "
        f"`--max-viewers` ({a.max_viewers}) in all",
        f"at most {SWEEP_MAX_AXIS} values per axis and {SWEEP_MAX_CELLS:,} cells",
        f"one port ({a.host}, this machine only",
        f"http://{a.host}:{a.port}/",
    ]


def _pin_facts() -> list[str]:
    from test_compat import declared

    from app import compat

    pins = declared()
    viser_below = re.search(r"<([\d.]+)", pins["viser"]).group(1)
    uvicorn_below = re.search(r"<([\d.]+)", pins["uvicorn"]).group(1)
    websockets_from = re.search(r">=([\d.]+)", pins["websockets"]).group(1)
    return [f"viser {compat.VISER_CHECKED.rsplit('.', 1)[0]} has no public way",
            f"(viser below {viser_below}, uvicorn below {uvicorn_below}, websockets from "
            f"{websockets_from})"]


def _model_facts() -> list[str]:
    s = solve(PRESETS["paper-prototype"]).summary
    return [f"({s.flap_pp_deg:.3f} deg peak-to-peak for the paper prototype)"]


#: Numbers in the prose that are not figures of the lab: citations, names, HTTP statuses (each
#: tested with its route), list numbering, and the suite's own run times, which the lead
#: measures on CI.
NOT_FIGURES = {
    "README.md": ["Biomimetics 2023, 8, 160", "Table 1", "about 12 minutes",
                  "422", "(exit status 2)"],
    "docs/using.md": ["Sane 1999", "Table 1", "422", "403", "429", "413 and 408", "3-D"],
    "docs/architecture.md": ["429", "1. ", "2. ", "3. ", "4. ", "5. ", "6. "],
}


def facts() -> dict[str, list[str]]:
    forces, lab = _forces_facts(), _lab_facts()
    return {"README.md": _model_facts() + lab[-1:],
            "docs/using.md": forces + lab[:-1],
            "docs/architecture.md": _pin_facts()}


def prose(text: str) -> str:
    """The text outside code blocks and code spans, on one line."""
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"<!--.*?-->", " ", text)
    return " ".join(text.split())


def numbers(text: str) -> list[str]:
    """Every number standing as a figure: not part of a name (c1, R-C-C-C) or an exponent."""
    return re.findall(r"(?<![\w^.\-])\d[\d,.]*\d|(?<![\w^.\-])\d(?![\w])", text)


@pytest.fixture(scope="module")
def computed():
    return facts()


@pytest.mark.parametrize("document", list(NOT_FIGURES))
def test_every_figure_quoted_is_the_one_computed(document, computed):
    text = prose((ROOT / document).read_text())
    missing = [fact for fact in computed[document] if " ".join(fact.split()) not in text]
    assert not missing, f"{document} does not say (or no longer says) {missing}"


@pytest.mark.parametrize("document", list(NOT_FIGURES))
def test_no_other_number_stands_in_the_prose(document, computed):
    text = re.sub(r"`[^`]*`", " ", prose((ROOT / document).read_text()))
    for known in [*computed[document], *NOT_FIGURES[document]]:
        text = text.replace(re.sub(r"`[^`]*`", " ", " ".join(known.split())), " ")
    assert numbers(text) == [], f"figures no test checks in {document}"


def test_the_number_finder_sees_figures_not_names():
    assert numbers("c1 and R-C-C-C at 38 Hz, 40,000 cells, 0.35 chords, mm^2, 7.08") == \
        ["38", "40,000", "0.35", "7.08"]


def placement_rows() -> list[tuple[list[str], list[str]]]:
    """(parameter names, prototype values) of docs/model.md's placement table."""
    text = MODEL.read_text()
    table = text[text.index("| parameter | symbol | paper prototype |"):].split("\n\n")[0]
    rows = []
    for row in table.splitlines()[2:]:
        names, _, values = (c.strip() for c in row.split("|")[1:4])
        rows.append((re.findall(r"`(\w+)`", names), [v.strip("` ") for v in values.split(",")]))
    return rows


def test_the_placement_table_gives_the_prototype_and_every_parameter():
    from dataclasses import fields

    from app.kinematics import Design

    prototype = PRESETS["paper-prototype"]
    seen = []
    for names, values in placement_rows():
        assert len(names) == len(values), names
        for name, value in zip(names, values):
            actual = getattr(prototype, name)
            if isinstance(actual, str):
                assert value == actual, name
            else:
                assert float(value) == pytest.approx(actual, abs=5e-5), name
        seen += names
    public = [f.name for f in fields(Design) if f.name not in (
        "part_density_g_cm3", "wing_areal_density_g_m2", "vehicle_mass_g", "wing_pitch_deg")]
    assert seen == public
    text = " ".join(MODEL.read_text().split())
    from app.kinematics.geometry import joint_axes

    ref = joint_axes(prototype)["c3"]
    assert f"({ref.point[2]:.1f} mm for the prototype: c3 crosses" in text


def test_using_names_the_lines_solve_prints_and_not_hover(capsys):
    """docs/using.md says which forces lines `python -m app solve` prints, and that hovering
    is the lift synthesis's answer, not solve's."""
    from app.cli import main

    assert main(["solve"]) == 0
    labels = {line[:18].strip() for line in capsys.readouterr().out.splitlines()}
    text = " ".join((ROOT / "docs" / "using.md").read_text().split())
    quoted = re.search(r"prints these figures for the paper prototype \(the (.*?) lines\)",
                       text).group(1)
    named = [n.strip('" ') for n in re.split(r", | and ", quoted)]
    assert set(named) <= labels, set(named) - labels
    assert not any("hover" in label for label in labels)
    assert "What hovering would take is not in `solve`'s output" in text
