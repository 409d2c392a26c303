"""Command line: `python -m app [serve|solve|meshes|presets]` (serve is the default)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .export.report import format_forces, format_summary, write_csv, write_json
from .export.share import differences
from .forces import forces_of
from .kinematics import (
    DESCRIPTIONS,
    METHODS,
    PRESETS,
    Design,
    DesignError,
    parameter_words,
    solve,
)
from .kinematics.design import parameter_choices, parameter_names, parameter_range
from .rooms.registry import DEFAULT_MAX_BROWSERS, DEFAULT_MAX_BROWSERS_PER_ROOM, DEFAULT_MAX_ROOMS


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Run the command line `argv` (default: sys.argv); `prog` names the program in usage
    lines: "flaplab" for the installed script, "python -m app" for the module."""
    args = _parser(prog or program_name()).parse_args(argv)
    return args.run(args)


def program_name(argv0: str | None = None) -> str:
    """How the user started the lab: "flaplab" (the installed script) or "python -m app"."""
    name = os.path.basename(argv0 if argv0 is not None else sys.argv[0])
    return "python -m app" if name in ("__main__.py", "-m", "") else name


def _parser(prog: str = "python -m app") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=(
        "FlapLab: the crank-driven triple-cylindrical-joint flapping mechanism, live."))
    sub = p.add_subparsers(dest="command")
    serve = sub.add_parser("serve", help="start the lab in the browser (the default)")
    _serve_options(serve)
    _serve_options(p)
    p.set_defaults(run=_serve)
    serve.set_defaults(run=_serve)

    s = sub.add_parser("solve", help="solve one crank turn and print its summary and forces")
    _design_options(s)
    s.add_argument("--samples", type=int, default=360)
    s.add_argument("--method", choices=METHODS, default="closed-form")
    s.add_argument("--csv", metavar="FILE", help="write the cycle's arrays as CSV")
    s.add_argument("--json", metavar="FILE", help="write the whole cycle as JSON")
    s.set_defaults(run=_solve)

    m = sub.add_parser("meshes", help="write every part and the whole mechanism as STL (mm) "
                       "and GLB (m) files")
    _design_options(m)
    m.add_argument("--out", default="meshes", metavar="DIR",
                   help="folder to write to (default: meshes, created if missing)")
    m.set_defaults(run=_meshes)

    ls = sub.add_parser("presets", help="list the named designs")
    ls.set_defaults(run=_presets)
    return p


def _design_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="paper-prototype", choices=sorted(PRESETS))
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change one parameter, e.g. crank_radius_mm=2.0 (repeatable)")


def _serve_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8000, help="public port (default 8000)")
    p.add_argument("--preset", default="paper-prototype", choices=sorted(PRESETS),
                   help="design to start with")
    p.add_argument("--review", action="store_true",
                   help="review mode: one presenter room; only the holder of the editor "
                        "link may change the design, everyone else follows")
    p.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                   help="also answer requests for this host name or address (repeatable; "
                        "always: the bound address, localhost, 127.0.0.1, [::1])")
    p.add_argument("--max-rooms", type=_positive_int, default=DEFAULT_MAX_ROOMS,
                   help=f"at most this many rooms at once (default {DEFAULT_MAX_ROOMS})")
    p.add_argument("--idle-minutes", type=float, default=15.0,
                   help="close a room nobody has been in for this long (default 15)")
    p.add_argument("--max-viewers", type=_positive_int, default=DEFAULT_MAX_BROWSERS,
                   help=f"at most this many connected viewer pages in all (default "
                        f"{DEFAULT_MAX_BROWSERS})")
    p.add_argument("--max-viewers-per-room", type=_positive_int,
                   default=DEFAULT_MAX_BROWSERS_PER_ROOM,
                   help=f"at most this many viewer pages in one room (default "
                        f"{DEFAULT_MAX_BROWSERS_PER_ROOM})")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def _serve(args: argparse.Namespace) -> int:
    from .server import run

    return run(host=args.host, port=args.port, preset=args.preset, review=args.review,
               max_rooms=args.max_rooms, allowed=args.allowed_host,
               idle_minutes=args.idle_minutes, max_viewers=args.max_viewers,
               max_viewers_per_room=args.max_viewers_per_room)


def _solve(args: argparse.Namespace) -> int:
    try:
        design = PRESETS[args.preset].replace(**_parse_sets(args.set))
        cycle = solve(design, args.samples, method=args.method)
    except DesignError as err:
        print(f"rejected ({err.reason}): {err.message}", file=sys.stderr)
        return 2
    forces = forces_of(cycle)
    print(format_summary(cycle, title=solve_title(args.preset, design)))
    print(format_forces(forces))
    if args.csv:
        write_csv(cycle, args.csv, forces)
        print(f"wrote {args.csv}")
    if args.json:
        write_json(cycle, args.json, forces)
        print(f"wrote {args.json}")
    return 0


def _meshes(args: argparse.Namespace) -> int:
    from .export.files import mesh_files  # trimesh: loaded by this command only

    try:
        files = mesh_files(PRESETS[args.preset].replace(**_parse_sets(args.set)))
    except DesignError as err:
        print(f"rejected ({err.reason}): {err.message}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (out / name).write_bytes(data)
    size = sum(map(len, files.values()))
    print(f"wrote {len(files)} files ({size / 1e3:.0f} kB) to {out}/: every part of "
          f"{args.preset} as <part>.stl and <part>.glb, the whole as mechanism.stl and "
          "mechanism.glb")
    return 0
def solve_title(preset: str, design: Design) -> str:
    """The preset's name, and what `--set` changed in it when anything was."""
    changed = differences(design, PRESETS[preset])
    if not changed:
        return preset
    items = ", ".join(f"{parameter_words(n)} {_value_text(n, v)}" for n, v in changed.items())
    return f"{preset} modified by --set ({items})"


def _value_text(name: str, value) -> str:
    rng = parameter_range(name)
    return f"{value:g} {rng.unit}" if rng else str(value)


def _parse_sets(items: list[str]) -> dict:
    changes: dict = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in parameter_names():
            raise DesignError("invalid-parameter", f"--set takes NAME=VALUE with NAME one of "
                              f"{', '.join(parameter_names())}; got {item!r}.", name or None)
        changes[name] = _parse_value(name, text.strip())
    return changes


def _parse_value(name: str, text: str):
    choices = parameter_choices(name)
    if choices is not None:
        for choice in choices:
            if str(choice) == text or (isinstance(choice, int) and text in (f"+{choice}",)):
                return choice
        raise DesignError("invalid-parameter", f"The {parameter_words(name)} must be one of "
                          f"{', '.join(map(str, choices))}, not {text!r}.", name)
    try:
        return float(text)
    except ValueError:
        unit = parameter_range(name).unit
        raise DesignError("invalid-parameter", f"The {parameter_words(name)} must be a number "
                          f"in {unit}, not {text!r}.", name) from None


def _presets(args: argparse.Namespace) -> int:
    width = max(map(len, PRESETS))
    for name, text in DESCRIPTIONS.items():
        print(f"{name:<{width}}  {text}")
    return 0


__all__ = ["main", "Design"]
