"""`pushlab` command line: one entry point that composes every service's subcommands.

Each service package may provide ``<service>/cli.py`` with ``register(sub, serve_sub)``; heavy
imports stay inside the handlers so ``pushlab --help`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pushlab.numerics import pin_numeric_paths

pin_numeric_paths()  # before anything loads numpy: trajectory hashes independent of the CPU

#: Modules whose ``register(sub, serve_sub)`` adds commands, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "pushlab.walk_cli",
    "pushlab.map_cli",
    "pushlab.sim.cli",
    "pushlab.controller.cli",
    "pushlab.router.cli",
    "pushlab.classifier.cli",
    "pushlab.recorder.cli",
    "pushlab.view_cli",
    "pushlab.demo.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pushlab", description="Push-recovery lab for humanoid robots (MuJoCo, Zenoh, K-means, Rerun)."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    serve = sub.add_parser("serve", help="run one service (sim, controller, router, classifier, recorder)")
    serve_sub = serve.add_subparsers(dest="service", metavar="SERVICE")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                continue  # that part of pushlab is not installed (yet)
            raise
        module.register(sub, serve_sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    return int(func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())


def console() -> None:
    sys.exit(main())
