"""`aliquot`: the cell's command line. Each subcommand lives in its own module with a `register(sub)`."""
from __future__ import annotations

import argparse
import importlib
import sys

#: (subcommand, module): each module defines register(subparsers) that adds its parser and sets `func`.
SUBCOMMANDS = (
    ("zones", "aliquot_planner.cli.zones"),
    ("interaction", "aliquot_planner.cli.interaction"),
    ("dynamics", "aliquot_planner.cli.dynamics"),
    ("bag", "aliquot_planner.cli.bag"),
    ("experiments", "aliquot_planner.cli.experiments"),
    ("preflight", "aliquot_planner.cli.preflight"),
    ("cell", "aliquot_planner.cli.cell"),
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available subcommand."""
    parser = argparse.ArgumentParser(prog="aliquot", description="Aliquoting cell: planning and analysis tools.")
    sub = parser.add_subparsers(dest="command", required=True)
    for _name, module in SUBCOMMANDS:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse argv and run the chosen subcommand; its return value is the exit code."""
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
