"""``pushlab serve sim --robot ID``."""

from __future__ import annotations

import argparse

from pushlab.sim.timing import Timing
from pushlab.transport import keys
from pushlab.transport.scheduling import add_scheduling_args, apply_from_args, freeze_loaded
from pushlab.transport.zenoh_config import add_zenoh_args, robot_id
from pushlab.vocabulary import SensorProfile

DEFAULTS = Timing()


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = serve_sub.add_parser("sim", help="run the MuJoCo sim worker of one robot over Zenoh")
    p.add_argument("--robot", required=True, metavar="ID", type=robot_id, help="robot id (one key chunk)")
    p.add_argument("--bodies-hz", type=float, default=keys.BODIES_HZ,
                   help=f"body poses rate in sim time (default {keys.BODIES_HZ:g}; 0 = off)")
    p.add_argument("--lockstep-timeout", type=float, default=DEFAULTS.lockstep_timeout_s, metavar="S",
                   help="lockstep: degraded after this long without a command "
                        f"(default {DEFAULTS.lockstep_timeout_s:g})")
    p.add_argument("--deadline-misses", type=int, default=DEFAULTS.degrade_after_misses, metavar="N",
                   help="realtime: degraded after N consecutive deadline misses "
                        f"(default {DEFAULTS.degrade_after_misses})")
    p.add_argument("--give-up", type=float, default=DEFAULTS.give_up_s, metavar="S",
                   help=f"end the episode after this long degraded (default {DEFAULTS.give_up_s:g})")
    p.add_argument("--sensors", choices=[str(s) for s in SensorProfile], default=SensorProfile.REALISTIC.value,
                   help="sensor profile of an episode whose start request names none (default realistic)")
    p.add_argument("--telemetry-drop", action="store_true",
                   help="let zenoh drop joints/zmp/bodies under congestion instead of blocking the sim")
    add_zenoh_args(p)
    add_scheduling_args(p)
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import logging

    from pushlab.sim.service import serve
    from pushlab.transport.zenoh_config import ZenohOptions

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    apply_from_args(args, "sim")  # before the session opens: its threads inherit it
    timing = Timing(lockstep_timeout_s=args.lockstep_timeout, degrade_after_misses=args.deadline_misses,
                    give_up_s=args.give_up)
    robot = keys.check_robot_id(args.robot)
    freeze_loaded()  # what is loaded by now (the episode's code came with serve) is never scanned again
    return serve(ZenohOptions.from_args(args), robot, None, timing, args.bodies_hz, args.telemetry_drop,
                 SensorProfile(args.sensors))
