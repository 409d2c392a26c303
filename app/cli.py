"""Command line: `python -m app [serve|solve|presets]` (serve is the default)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .export.report import format_summary, write_csv, write_json
from .export.share import differences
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


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return args.run(args)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m app", description=(
        "FlapLab: the crank-driven triple-cylindrical-joint flapping mechanism, live."))
    sub = p.add_subparsers(dest="command")
    serve = sub.add_parser("serve", help="start the lab in the browser (the default)")
    _serve_options(serve)
    _serve_options(p)
    p.set_defaults(run=_serve)
    serve.set_defaults(run=_serve)

    s = sub.add_parser("solve", help="solve one crank turn and print its summary")
    s.add_argument("--preset", default="paper-prototype", choices=sorted(PRESETS))
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change one parameter, e.g. crank_radius_mm=2.0 (repeatable)")
    s.add_argument("--samples", type=int, default=360)
    s.add_argument("--method", choices=METHODS, default="closed-form")
    s.add_argument("--csv", metavar="FILE", help="write the cycle's arrays as CSV")
    s.add_argument("--json", metavar="FILE", help="write the whole cycle as JSON")
    s.set_defaults(run=_solve)

    ls = sub.add_parser("presets", help="list the named designs")
    ls.set_defaults(run=_presets)
    return p


def _serve_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8000, help="public port (default 8000)")
    p.add_argument("--preset", default="paper-prototype", choices=sorted(PRESETS),
                   help="design to start with")
    p.add_argument("--review", action="store_true",
                   help="review mode: only the holder of the editor link may change the design")


def _serve(args: argparse.Namespace) -> int:
    from .server import run

    return run(host=args.host, port=args.port, preset=args.preset,
               review=getattr(args, "review", False))


def _solve(args: argparse.Namespace) -> int:
    try:
        design = PRESETS[args.preset].replace(**_parse_sets(args.set))
        cycle = solve(design, args.samples, method=args.method)
    except DesignError as err:
        print(f"rejected ({err.reason}): {err.message}", file=sys.stderr)
        return 2
    print(format_summary(cycle, title=solve_title(args.preset, design)))
    if args.csv:
        write_csv(cycle, args.csv)
        print(f"wrote {args.csv}")
    if args.json:
        write_json(cycle, args.json)
        print(f"wrote {args.json}")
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
