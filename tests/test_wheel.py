"""The built wheel runs the whole lab: a fresh venv outside the checkout, given only the wheel.

The wheel is built from a copy of the checkout (`pip wheel --no-deps`, so no stale build/
folder of the checkout can leak into it), installed into a new venv in a temporary folder
(no system site-packages; pip fetches the dependencies, from its cache when it has them), and
`flaplab --port P` is started there, away from the checkout and without PYTHONPATH. It must
serve what an editable install serves. Measured here: about 30 s of CPU, 30 s of wall time
on a quiet machine and up to 2.5 min on a loaded one (installing numpy, scipy, viser and the
rest into the new venv is most of it).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import venv
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser

from app.web.docs import ASSETS_URL

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "static"
INSTALL_TIMEOUT_S = 900       # a cold pip cache downloads ~150 MB of dependencies
START_TIMEOUT_S = 60
#: What never goes into the copy the wheel is built from.
NOT_SOURCES = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "__pycache__",
                                     ".pytest_cache", ".hypothesis", ".ruff_cache", "out")


pytestmark = pytest.mark.slow     # builds a wheel and a fresh venv: about a minute


@contextlib.contextmanager
def installed_wheel() -> Iterator[tuple[Path, Path]]:
    """Build the wheel and install it into a fresh venv; yields (wheel, venv), removed after."""
    with tempfile.TemporaryDirectory(prefix="flaplab-wheel-") as tmp:
        tmp = Path(tmp)
        source = tmp / "source"
        shutil.copytree(ROOT, source, symlinks=True, ignore=NOT_SOURCES)
        run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
             "--wheel-dir", str(tmp / "dist"), str(source)], cwd=tmp)
        (wheel,) = (tmp / "dist").glob("flaplab-*.whl")
        shutil.rmtree(source)
        env_dir = tmp / "venv"
        venv.create(env_dir, with_pip=True, system_site_packages=False)
        run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
            cwd=tmp)
        yield wheel, env_dir


def run(command: list[str], cwd: Path) -> str:
    """Run a command away from the checkout, without this test's PYTHONPATH; its stdout."""
    done = subprocess.run(command, cwd=cwd, env=clean_env(), capture_output=True, text=True,
                          timeout=INSTALL_TIMEOUT_S)
    assert done.returncode == 0, f"{command} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def wheel_env() -> Iterator[tuple[Path, Path]]:
    with installed_wheel() as pair:
        yield pair


@pytest.fixture(scope="module")
def lab(wheel_env) -> Iterator[str]:
    """`flaplab --port P` of the installed wheel, run from its venv's folder; yields the URL."""
    env_dir = wheel_env[1]
    port = free_port()
    proc = subprocess.Popen([str(env_dir / "bin" / "flaplab"), "--port", str(port)],
                            cwd=env_dir, env=clean_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()   # the first line is flushed once the port listens
        match = re.search(r"open (http://\S+/) ", line)
        assert match, line + (proc.stderr.read() if proc.poll() is not None else "")
        assert match.group(1) == f"http://127.0.0.1:{port}/"
        yield match.group(1)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(START_TIMEOUT_S) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(START_TIMEOUT_S)


def test_wheel_contains_the_static_folder_byte_for_byte(wheel_env):
    wheel, _ = wheel_env
    with zipfile.ZipFile(wheel) as archive:
        packed = {name.removeprefix("app/static/"): archive.read(name)
                  for name in archive.namelist() if name.startswith("app/static/")}
    sources = {p.relative_to(STATIC).as_posix(): p.read_bytes()
               for p in STATIC.rglob("*") if p.is_file()}
    assert sources and packed == sources


def test_the_venv_imports_the_installed_package_not_the_checkout(wheel_env):
    env_dir = wheel_env[1]
    where = run([str(env_dir / "bin" / "python"), "-c", "import app; print(app.__file__)"],
                cwd=env_dir).strip()
    assert Path(where).is_relative_to(env_dir) and not Path(where).is_relative_to(ROOT)


def test_installed_flaplab_serves_the_about_page_lab_docs_and_api(lab):
    with httpx.Client(base_url=lab, timeout=30) as http:
        about = http.get("/about")
        assert about.status_code == 200
        assert about.content == (STATIC / "about.html").read_bytes()
        assert http.get("/static/style.css").content == (STATIC / "style.css").read_bytes()
        for entrance in ("/", "/viewer/"):          # both lead to a room of the lab's own
            viewer = http.get(entrance, follow_redirects=True)
            assert viewer.status_code == 200 and "/r/" in str(viewer.url)
            assert "/viser-client/" in viewer.text          # viser's client, as files
        client = http.get(f"/viser-client/{viser.__version__}/client.js")
        assert client.status_code == 200 and len(client.content) > 1_000_000
        for page, asset in (("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")):
            docs = http.get(page)
            assert docs.status_code == 200 and f"{ASSETS_URL}/{asset}" in docs.text
            assert http.get(f"{ASSETS_URL}/{asset}").status_code == 200
        health = http.get("/api/health")
        assert health.status_code == 200 and health.json()["status"] == "ok"
        solved = http.post("/api/solve", json={"arrays": False})
        assert round(solved.json()["summary"]["flap_pp_deg"], 3) == 17.945


def test_installed_flaplab_runs_its_other_commands(wheel_env, tmp_path):
    flaplab = str(wheel_env[1] / "bin" / "flaplab")
    assert "paper-prototype" in run([flaplab, "presets"], cwd=tmp_path)
    assert "peak-to-peak 17.945 deg" in run([flaplab, "solve"], cwd=tmp_path)
    run([flaplab, "meshes", "--out", "parts"], cwd=tmp_path)
    written = {p.name: p.read_bytes() for p in (tmp_path / "parts").iterdir()}
    shipped = {p.name: p.read_bytes() for p in (ROOT / "meshes").iterdir()
               if p.suffix in (".stl", ".glb")}
    assert len(written) == 24 and written == shipped
