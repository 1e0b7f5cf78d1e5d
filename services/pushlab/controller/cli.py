"""``pushlab serve controller [--robot ID]... | --all``."""

from __future__ import annotations

import argparse

from pushlab.transport.scheduling import add_scheduling_args, apply_from_args, freeze_loaded
from pushlab.transport.zenoh_config import add_zenoh_args, robot_id
from pushlab.vocabulary import STRATEGY_SET_NAMES


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = serve_sub.add_parser("controller", help="answer robots' states with joint commands over Zenoh")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--robot", action="append", metavar="ID", type=robot_id, help="serve this robot (repeatable)")
    g.add_argument("--all", action="store_true", help="serve every robot on the network (default)")
    p.add_argument("--core", choices=("walking", "echo"), default="walking",
                   help="controller core: walking (pushlab.episode.runner.make_controller) or echo (a null core "
                        "for transport benchmarks)")
    p.add_argument("--strategy-from-classifier", metavar="MODELS_DIR", default=None,
                   help="let a trained push model's predicted level choose the recovery strategy")
    p.add_argument("--strategies", choices=STRATEGY_SET_NAMES, default=None,
                   help="use this strategy set whatever the episode asks for (default: the episode's; "
                        "e.g. none for a deliberately weaker controller)")
    add_zenoh_args(p)
    add_scheduling_args(p)
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import logging
    import sys

    from pushlab.controller.dispatch import FACTORIES, with_strategies
    from pushlab.controller.service import serve
    from pushlab.transport import keys
    from pushlab.transport.zenoh_config import ZenohOptions

    if args.strategies is not None and args.core != "walking":
        print("pushlab serve controller: --strategies needs the walking core", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    apply_from_args(args, "controller")  # before the session opens: its threads inherit it
    robots = None if args.all or not args.robot else [keys.check_robot_id(r) for r in args.robot]
    factory = FACTORIES[args.core]
    if args.core == "walking":  # the core's code (numpy, scipy, MuJoCo) loaded before the service says it is
        import pushlab.episode.runner  # noqa: F401  ready: the first state of the first episode is answered at once
    if args.strategy_from_classifier:  # the CLI composes services: the classifier's model, in this core
        from pushlab.analysis.level_policy import push_level_policy
        from pushlab.episode.runner import EpisodeConfig, make_controller

        policy = push_level_policy(args.strategy_from_classifier)

        def factory(config: dict):
            return make_controller(EpisodeConfig.from_dict(config), policy)

    if args.strategies is not None:
        factory = with_strategies(factory, args.strategies)
    freeze_loaded()  # what is loaded by now is never scanned again: full collections of about 1 ms
    return serve(ZenohOptions.from_args(args), robots, None, factory)
