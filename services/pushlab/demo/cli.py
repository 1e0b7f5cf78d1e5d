"""``pushlab demo``: what ``make demo`` runs."""

from __future__ import annotations

import argparse
import shlex

from pushlab.config import every_core


def _levels(text: str) -> tuple[str, ...]:
    from pushlab.config import PUSH_LEVEL_NAMES

    levels = tuple(x for x in text.split(",") if x)
    bad = [x for x in levels if x not in PUSH_LEVEL_NAMES]
    if bad or not levels:
        raise argparse.ArgumentTypeError(f"levels must be a comma list of {','.join(PUSH_LEVEL_NAMES)}")
    return levels


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = sub.add_parser("demo", help="run the whole system on loopback: pushes, recovery, classifier, recordings")
    p.add_argument("--out", default="recordings", metavar="DIR", help="recordings folder (default recordings)")
    p.add_argument("--models", default="models", metavar="DIR", help="model store (default models)")
    p.add_argument("--dataset", default=".cache/pushlab/demo-push-dataset", metavar="DIR",
                   help="cached training dataset (generated when no push model exists)")
    p.add_argument("--levels", type=_levels, default=None, metavar="L1,L2",
                   help="push levels of the normal-gait episodes (default: all four)")
    p.add_argument("--steps", type=int, default=None, help="walking steps per episode (default 6)")
    p.add_argument("--no-crouch", action="store_true", help="skip the crouch-gait episode")
    p.add_argument("--no-classifier", action="store_true", help="run without the classifier")
    p.add_argument("--no-recorder", action="store_true", help="run without the recorder")
    p.add_argument("--no-train", action="store_true", help="never train (use an existing model or none)")
    p.add_argument("--train-trials", type=int, default=32, help="episodes in the training dataset (default 32)")
    p.add_argument("--workers", type=int, default=every_core(),
                   help=f"processes for dataset generation (default: every core, {every_core()} here)")
    p.add_argument("--json", action="store_true", help="print one JSON object (progress goes to stderr)")
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    import json
    import signal
    import sys
    from pathlib import Path

    from pushlab.demo.run import DemoOptions, Progress, run_demo
    from pushlab.demo.table import render

    opts = DemoOptions(out=Path(args.out), models=Path(args.models), dataset=Path(args.dataset),
                       crouch=not args.no_crouch, classifier=not args.no_classifier, recorder=not args.no_recorder,
                       train=not args.no_train, train_trials=args.train_trials, workers=args.workers)
    if args.levels:
        opts.levels = args.levels
    if args.steps:
        opts.steps = args.steps
    progress = Progress(sys.stderr if args.json else sys.stdout)

    def on_term(signum, frame) -> None:  # noqa: ARG001 - SIGTERM stops the services like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    try:
        result = run_demo(opts, progress)
    except KeyboardInterrupt:
        progress("interrupted; every process it started is stopped")
        return 130
    except (RuntimeError, TimeoutError) as exc:
        progress(f"demo failed: {exc}")
        if args.json:
            print(json.dumps({"error": str(exc)}))
        return 1
    if args.json:
        print(json.dumps(result))
        return 0
    print()
    print(render(result["episodes"]))
    print()
    for name, note in result["notes"].items():
        print(f"note: {name}: {note}")
    if result["recordings"]:
        print(recordings_hint(result["recordings"], opts.out))
    print(f"done in {result['wall_s']:.0f} s; every process stopped (exit codes {result['exit_codes']})")
    return 0


def recordings_hint(recordings: list[str], out) -> str:
    """How to open the demo's recordings: ``pushlab view`` one, all, or in a browser."""
    first = shlex.quote(str(recordings[0]))
    folder = shlex.quote(str(out))
    return "\n".join([
        f"recordings ({len(recordings)}) in {out}/; open one in the Rerun viewer, e.g.",
        f"  pushlab view {first}",
        f"or all of them: pushlab view {folder}   (in a browser: pushlab view {folder} --web)",
        f"(the viewer itself: {_rerun_command()} {first})",
    ])


def _rerun_command() -> str:
    """``rerun`` if it is on PATH, else the viewer beside this Python (e.g. ``.venv/bin/rerun``)."""
    import os
    import shutil
    import sys
    from pathlib import Path

    if shutil.which("rerun"):
        return "rerun"
    exe = Path(sys.executable).with_name("rerun")
    try:
        return os.path.relpath(exe)
    except ValueError:
        return str(exe)
