"""``pushlab serve controller [--robot ID]... | --all``."""

from __future__ import annotations

import argparse

from pushlab.transport.zenoh_config import add_zenoh_args, robot_id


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
    add_zenoh_args(p)
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import logging

    from pushlab.controller.dispatch import FACTORIES
    from pushlab.controller.service import serve
    from pushlab.transport import keys
    from pushlab.transport.zenoh_config import ZenohOptions

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    robots = None if args.all or not args.robot else [keys.check_robot_id(r) for r in args.robot]
    factory = FACTORIES[args.core]
    if args.strategy_from_classifier:  # the CLI composes services: the classifier's model, in this core
        from pushlab.analysis.level_policy import push_level_policy
        from pushlab.episode.runner import EpisodeConfig, make_controller

        policy = push_level_policy(args.strategy_from_classifier)

        def factory(config: dict):
            return make_controller(EpisodeConfig.from_dict(config), policy)

    return serve(ZenohOptions.from_args(args), robots, None, factory)
