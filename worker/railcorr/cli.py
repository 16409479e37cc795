"""The ``railcorr`` command line: a thin layer over the solver and the service.

``run``, ``presets`` and ``schema`` use only the solver library; ``serve`` and
``admin`` are handed to the service package (``railcorr_api.cli``), imported
only when asked for, so the solver stays usable without the web stack.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from pydantic import ValidationError

from .schema import TrackModel, RigModel, format_validation_error, parse_study, study_json_schema

PRESETS = {
    "paper-track": (TrackModel, "Ballasted track of paper section 2.1.1: 20.54 m 54E1 rail, 34 spans of 0.6 m."),
    "paper-rig": (RigModel, "Laboratory rig of paper section 2.3: 1.6 m 1/5-scale rail, 8 constraints on an I-beam."),
}


def _fail(errors: list[dict[str, str]]) -> int:
    for err in errors:
        print(f"error: {err['field']}: {err['message']}", file=sys.stderr)
    return 2


def cmd_run(args: argparse.Namespace) -> int:
    try:
        data = json.loads(Path(args.study).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return _fail([{"field": "(file)", "message": f"cannot read study {args.study}: {exc}"}])
    try:
        study = parse_study(data)
    except ValidationError as exc:
        return _fail(format_validation_error(exc))
    except ValueError as exc:
        return _fail([{"field": "(study)", "message": str(exc)}])

    from .studies import run_study

    def report(fraction: float, phase: str) -> None:
        if args.progress:
            print(f"{100 * fraction:5.1f} %  {phase}", file=sys.stderr, flush=True)

    formats = None
    if args.formats is not None:
        from .export_files import parse_formats

        try:
            formats = parse_formats(args.formats)
        except ValueError as exc:
            return _fail([{"field": "--formats", "message": str(exc).removeprefix("--formats: ")}])
        if not args.out:
            return _fail([{"field": "--formats", "message": "needs --out DIR (where the files go)"}])
    result = run_study(study, progress=report)
    if args.out:
        if formats is None or "npz" in formats or "json" in formats:
            result.write(args.out)
        if formats:
            from .export_files import write_items

            write_items(result.items, args.out, formats, getattr(study, "modal_damping_ratio", None))
    json.dump(result.summary, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def cmd_presets(args: argparse.Namespace) -> int:
    listing = [
        {"preset": name, "description": text, "defaults": cls().model_dump(mode="json")}
        for name, (cls, text) in PRESETS.items()
    ]
    json.dump(listing, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    json.dump(study_json_schema(), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="railcorr", description="Short pitch rail corrugation studies.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a study file and print its JSON summary")
    run.add_argument("study", help="study JSON file (see examples/)")
    run.add_argument("--out", help="also write every result array (.npz) and its metadata (.json) here")
    run.add_argument(
        "--formats",
        help="with --out: comma-separated file formats, of csv, uff, npz, json (default npz,json): "
        "CSV with 'name [unit]' headers, UFF 58 (FRFs, coherence, time signals, spectra) and 15 + 55 (modes)",
    )
    run.add_argument("--progress", action="store_true", help="print progress to stderr")
    run.set_defaults(func=cmd_run)

    presets = sub.add_parser("presets", help="list the model presets and their defaults")
    presets.set_defaults(func=cmd_presets)

    schema = sub.add_parser("schema", help="print the study JSON Schema")
    schema.set_defaults(func=cmd_schema)

    try:
        from railcorr_api.cli import add_service_commands
    except ImportError:
        add_service_commands = None
    if add_service_commands is not None:
        add_service_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
