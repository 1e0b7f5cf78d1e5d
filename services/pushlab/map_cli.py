"""`pushlab map`: the phase-by-direction push-recovery map (``pushlab.analysis.push_map``)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from pushlab.analysis.options import (
    DEFAULT_POLICY_TASK,
    EDGE_FACTORS,
    POLICY_TASKS,
    STEPS,
    STEPS_AFTER,
    TOLERANCE_DV_MPS,
)
from pushlab.config import DEFAULT_GAIT, GAIT_NAMES
from pushlab.vocabulary import STRATEGY_SET_NAMES, StrategySet
from pushlab.walk_cli import add_sensors_argument

if TYPE_CHECKING:
    from pushlab.analysis.push_map import MapSettings


def register(sub, serve_sub) -> None:
    m = sub.add_parser("map", help="largest recovered push per direction and gait phase (a map with a figure)")
    m.add_argument("--gait", choices=GAIT_NAMES, default=DEFAULT_GAIT)
    m.add_argument("--directions", type=int, default=8, help="push directions, every 360/N deg (default 8)")
    m.add_argument("--phases", type=int, default=8, help="push instants over one gait cycle (default 8)")
    m.add_argument("--strategies", choices=STRATEGY_SET_NAMES, default=StrategySet.ANKLE_HIP_STEP.value)
    add_sensors_argument(m)
    m.add_argument("--workers", type=int, default=None,
                   help="local processes, or sim workers with --controller-connect (default: os.cpu_count())")
    m.add_argument("--dask-scheduler", default=None, metavar="ADDR",
                   help="run the cells on this Dask scheduler (tcp://host:port) instead of local processes")
    m.add_argument("--controller-connect", default=None, metavar="ENDPOINT",
                   help="measure the controller service found at this Zenoh router (e.g. tcp/127.0.0.1:7447) "
                        "instead of the built-in one in-process: one sim worker per --workers, lockstep episodes")
    m.add_argument("--out", required=True, metavar="DIR", help="writes DIR/map.json, cells.parquet, map.png")
    m.add_argument("--json", action="store_true", help="print map.json's object instead of the table")
    m.add_argument("--compare", default=None, metavar="OTHER_DIR",
                   help="another map of the same grid: drawn over the polar plot, compared cell by cell")
    m.add_argument("--strategy-from-classifier", default=None, metavar="MODELS_DIR",
                   help="a trained model (--policy-task, features exactly impact_dv) chooses the strategy in "
                        "the loop instead of the analytic bounds")
    m.add_argument("--policy-task", choices=POLICY_TASKS, default=DEFAULT_POLICY_TASK,
                   help=f"the task of the model that chooses the strategy: push (its level) or strategy (the "
                        f"strategy need; default {DEFAULT_POLICY_TASK})")
    m.add_argument("--edge-from", default=None, metavar="OTHER_DIR",
                   help="try the edge pushes at the factors of this map's cell impulses (the same pushes in "
                        "both maps, so their success rates compare)")
    m.add_argument("--steps-after", type=int, default=STEPS_AFTER,
                   help=f"footsteps to walk after the push to pass (default {STEPS_AFTER})")
    m.add_argument("--tolerance", type=float, default=TOLERANCE_DV_MPS, metavar="DV_MPS",
                   help=f"bisection resolution in COM velocity change (default {TOLERANCE_DV_MPS} m/s)")
    m.add_argument("--edge-factors", default=",".join(f"{f:g}" for f in EDGE_FACTORS), metavar="F,F,...",
                   help="pushes tried around each edge, as multiples of its impulse")
    m.add_argument("--steps", type=int, default=STEPS, help=f"the walk's planned footsteps (default {STEPS})")
    m.set_defaults(func=_map)


def _settings(args: argparse.Namespace) -> MapSettings:
    from pushlab.analysis.push_map import MapSettings

    try:
        factors = tuple(float(f) for f in args.edge_factors.split(",") if f.strip())
    except ValueError:
        raise ValueError(f"--edge-factors must be numbers separated by commas: {args.edge_factors!r}") from None
    return MapSettings(args.gait, args.directions, args.phases, args.strategies, args.sensors, args.steps_after,
                       args.tolerance, factors, args.steps, args.strategy_from_classifier, args.policy_task)


def format_map(result: dict) -> str:
    """The weakest phase per direction, in m/s and as a Froude number."""
    lines = [f"push map: {result['gait']} gait, {result['sensors']} sensors, {result['strategies']}, "
             f"z_com {result['z_com_m']:.3f} m, {len(result['cells'])} cells, {result['wall_time_s']:.0f} s, "
             f"controller {result.get('controller', 'built-in')}, strategy from "
             f"{result.get('strategy_policy', 'analytic bounds')}",
             "direction  weakest dv (m/s)  Froude  strongest dv (m/s)"]
    for d, v in result["min_by_direction"].items():
        lines.append(f"{float(d):9g}  {v:16.3f}  {result['min_froude_by_direction'][d]:6.3f}  "
                     f"{result['max_by_direction'][d]:18.3f}")
    lines.append("weakest by relative direction: " + ", ".join(
        f"{k or '-'} {v:.3f}" for k, v in sorted(result["min_by_relative_direction"].items())))
    cmp = result.get("compare")
    if cmp:
        rate = lambda r: "-" if r is None else f"{r:.2f}"  # noqa: E731
        lines.append(f"against {cmp['other']}: {cmp['n']} cells ({cmp['unmatched']} not in it), "
                     f"{cmp['better']} better, {cmp['worse']} worse, "
                     f"{cmp['level']} level (largest recovered push, +-{result['settings']['tolerance_dv']} m/s); "
                     f"edge success {rate(cmp['mean_success_rate'])} against {rate(cmp['other_mean_success_rate'])}"
                     + (" (the same pushes)" if cmp["same_edge_pushes"] else " (each around its own edge)"))
        fair = cmp.get("recovered_without_others_maxima")
        if fair:
            lines.append(f"  without the other map's own maxima (recovered there by construction): "
                         f"{fair[0]} against {fair[1]} of {fair[2]} pushes recovered")
    return "\n".join(lines)


def _check(args: argparse.Namespace) -> None:
    """The options that cannot go together (before any measurement)."""
    if args.workers is not None and args.workers < 1:
        raise ValueError("--workers must be >= 1")
    if args.controller_connect is not None:
        if args.dask_scheduler:
            raise ValueError("--controller-connect and --dask-scheduler exclude each other")
        if not args.controller_connect.strip():
            raise ValueError("--controller-connect needs an endpoint, e.g. tcp/127.0.0.1:7447")
        if args.strategy_from_classifier:
            raise ValueError("--strategy-from-classifier sets the built-in controller's policy; an external "
                             "controller (--controller-connect) chooses its own")


def _measure(settings: MapSettings, args: argparse.Namespace, edge_of: dict | None = None) -> dict:
    """The map: in-process (or on Dask) with the built-in controller, or against the controller
    service at ``--controller-connect`` (the CLI composes: the remote runner lives in the services)."""
    from pushlab.analysis.push_map_run import push_map

    if args.controller_connect is None:
        return push_map(settings, args.workers, args.dask_scheduler, edge_of=edge_of)
    from pushlab.map_remote import RemoteCells

    with RemoteCells(args.controller_connect, settings.sensors, args.workers) as runner:
        result = push_map(settings, runner=runner, edge_of=edge_of)
        result["trials"] = runner.trial_stats()
    return result


def _map(args: argparse.Namespace) -> int:
    from pushlab.analysis.push_map import compare_cells, edge_bases
    from pushlab.analysis.push_map_io import load_map, write_map

    try:
        _check(args)
        settings = _settings(args)
        compare = load_map(args.compare) if args.compare else None  # checked before the long measurement
        if compare is not None and (compare["gait"], compare.get("sensors")) != (settings.gait, settings.sensors):
            raise ValueError(f"--compare {args.compare} is a map of the {compare['gait']} gait with "
                             f"{compare.get('sensors')} sensors, this one {settings.gait} / {settings.sensors}")
        edge_of = load_map(args.edge_from) if args.edge_from else None
        if edge_of is not None:
            edge_bases(edge_of, settings)  # the same grid, or ValueError before measuring
        result = _measure(settings, args, edge_of)
        if edge_of is not None:
            result["edge_from"] = str(args.edge_from)
        if compare is not None:
            result["compare"] = {"other": str(args.compare), **compare_cells(result, compare, settings.tolerance_dv)}
        paths = write_map(result, args.out, compare)
    except (ValueError, OSError) as exc:  # OSError: also map_remote.RemoteMapError (a ConnectionError)
        print(f"pushlab map: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result) if args.json else format_map(result))
    print("wrote " + ", ".join(str(p) for p in paths.values()), file=sys.stderr if args.json else sys.stdout)
    return 0
