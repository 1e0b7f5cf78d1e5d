"""`pushlab walk`: one episode in-process (or through the Zenoh services with --via-zenoh)."""

from __future__ import annotations

import argparse
import json
import re
import sys

from pushlab.config import CONTROL_HZ, DEFAULT_GAIT, GAIT_NAMES, PUSH_LEVEL_NAMES, every_core
from pushlab.episode.config import EpisodeConfig
from pushlab.vocabulary import STRATEGY_SET_NAMES, PushMode, SensorProfile, StrategySet
from pushlab.world.pushes import PushSpec

#: ``LEVEL@T[:ANGLE]`` or ``IMPULSE_NS Ns@T[:ANGLE]`` (seconds, degrees; 0 = forward).
PUSH_RE = re.compile(
    r"^(?:(?P<impulse>[0-9.]+(?:[eE][-+]?[0-9]+)?)\s*[Nn]s|(?P<level>[a-z-]+))"
    r"@(?P<t>[0-9.]+)(?::(?P<angle>[-+]?[0-9.]+))?$"
)
PUSH_FORMS = "LEVEL@T_SECONDS[:ANGLE_DEG] or IMPULSE_NSNs@T_SECONDS[:ANGLE_DEG]"
SENSOR_PROFILE_NAMES: tuple[str, ...] = tuple(s.value for s in SensorProfile)


def add_sensors_argument(p: argparse.ArgumentParser) -> None:
    """``--sensors ideal|realistic`` (default realistic): how the robot's sensors read the plant."""
    p.add_argument("--sensors", choices=SENSOR_PROFILE_NAMES, default=str(EpisodeConfig.sensors),
                   help="sensor profile: realistic (noise, bias, latency; default) or ideal (exact readings)")


def parse_push(text: str) -> PushSpec:
    """``LEVEL@T_SECONDS[:ANGLE_DEG]`` (a ball level) or ``12.5Ns@T_SECONDS[:ANGLE_DEG]`` (an exact
    impulse in N s) -> a validated PushSpec."""
    m = PUSH_RE.match(text.strip())
    if not m:
        raise argparse.ArgumentTypeError(
            f"push must be {PUSH_FORMS} with LEVEL in {', '.join(PUSH_LEVEL_NAMES)}: {text!r}"
        )
    try:
        t, angle = float(m["t"]), float(m["angle"] or 0.0)
        if m["impulse"] is not None:
            spec = PushSpec(PushMode.IMPULSE, t, angle, impulse_ns=float(m["impulse"]))
        else:
            spec = PushSpec(m["level"], t, angle)
        return spec.validate()
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc}; a push is {PUSH_FORMS}: {text!r}") from None


def add_episode_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gait", choices=GAIT_NAMES, default=DEFAULT_GAIT)
    p.add_argument("--steps", type=int, default=EpisodeConfig.steps)
    p.add_argument("--speed", type=float, default=None, help="m/s (default: the gait's)")
    p.add_argument("--push", action="append", type=parse_push, default=[], metavar="PUSH",
                   help=f"a push (repeatable): {PUSH_FORMS}, e.g. medium@2.4:90 or 12.5Ns@2.4:90")
    p.add_argument("--seed", type=int, default=EpisodeConfig.seed)
    p.add_argument("--control-hz", type=int, default=CONTROL_HZ)
    p.add_argument("--strategies", choices=STRATEGY_SET_NAMES, default=StrategySet.ANKLE_HIP_STEP.value)
    add_sensors_argument(p)


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = sub.add_parser("walk", help="run one walking episode and print its summary")
    add_episode_arguments(p)
    p.add_argument("--via-zenoh", action="store_true", help="run it through local sim + controller services")
    p.add_argument("--strategy-from-classifier", metavar="MODELS_DIR", default=None,
                   help="let a trained model (--policy-task) choose the strategy (in-process)")
    add_policy_task_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--record", metavar="FILE.rrd", default=None,
                   help="also write the episode's Rerun recording (what `pushlab serve recorder` writes; "
                        "in-process, no services); open it with `pushlab view FILE.rrd`")
    p.set_defaults(func=_walk)
    b = sub.add_parser("boundary", help="largest recoverable push per strategy set, next to the analytic bounds")
    b.add_argument("--gait", choices=GAIT_NAMES, default=DEFAULT_GAIT)
    b.add_argument("--direction", type=float, default=0.0, metavar="ANGLE_DEG", help="0 = from behind")
    b.add_argument("--phases", type=int, default=8)
    b.add_argument("--workers", type=int, default=every_core(),
                   help=f"local processes (default: every core, {every_core()} here)")
    add_sensors_argument(b)
    b.add_argument("--json", action="store_true")
    add_boundary_plot_arguments(b)
    b.set_defaults(func=_boundary)
    c = sub.add_parser("compare-strategy-choice",
                       help="recovery with the analytic strategy choice vs the classifier's predicted level")
    c.add_argument("--models", required=True, metavar="DIR")
    add_policy_task_argument(c)
    c.add_argument("--gait", choices=GAIT_NAMES, default=DEFAULT_GAIT)
    c.add_argument("--steps", type=int, default=12)
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_compare_choice)


def add_policy_task_argument(p: argparse.ArgumentParser) -> None:
    """``--policy-task``: which task's model chooses the strategy (``level_policy.POLICY_TASKS``)."""
    from pushlab.analysis.options import DEFAULT_POLICY_TASK, POLICY_TASKS

    p.add_argument("--policy-task", choices=POLICY_TASKS, default=DEFAULT_POLICY_TASK,
                   help=f"the model's task: push (its level picks the strategy) or strategy (the predicted "
                        f"strategy need; default {DEFAULT_POLICY_TASK})")


def add_boundary_plot_arguments(b: argparse.ArgumentParser) -> None:
    """``--plot``, ``--from-json``, ``--compare``, ``--compare-layout`` of ``pushlab boundary``."""
    b.add_argument("--plot", metavar="FILE.png", default=None,
                   help="draw the per-phase boundaries with the analytic bounds to a PNG")
    b.add_argument("--from-json", metavar="RESULT.json", default=None,
                   help="read a saved `pushlab boundary --json` result instead of running episodes "
                        "(--gait, --direction, --phases, --sensors are then the file's)")
    b.add_argument("--compare", metavar="OTHER.json", default=None,
                   help="a second saved result drawn with the first (e.g. ideal against realistic sensing)")
    b.add_argument("--compare-layout", default=None, metavar="LAYOUT",
                   help="side-by-side (the second result in its own panel; default) or overlay (over the first)")


def config_from_args(args: argparse.Namespace) -> EpisodeConfig:
    return EpisodeConfig(
        gait=args.gait,
        steps=args.steps,
        speed=args.speed,
        seed=args.seed,
        control_hz=args.control_hz,
        pushes=list(args.push),
        strategies=args.strategies,
        sensors=args.sensors,
    )


def _walk(args: argparse.Namespace) -> int:
    try:
        cfg = config_from_args(args)
    except ValueError as exc:
        print(f"pushlab walk: {exc}", file=sys.stderr)
        return 2
    if args.via_zenoh:
        for flag, given in (("--strategy-from-classifier", args.strategy_from_classifier), ("--record", args.record)):
            if given:
                print(f"pushlab walk: {flag} runs in-process only (with --via-zenoh, run `pushlab serve recorder`)"
                      if flag == "--record" else f"pushlab walk: {flag} runs in-process only", file=sys.stderr)
                return 2
        from pushlab.sim.local import run_via_zenoh

        summary = run_via_zenoh(cfg)
    else:
        from pushlab.episode.runner import run_episode

        policy = None
        if args.strategy_from_classifier:
            from pushlab.analysis.level_policy import push_level_policy

            try:
                policy = push_level_policy(args.strategy_from_classifier, task=args.policy_task)
            except (ValueError, OSError) as exc:
                print(f"pushlab walk: {exc}", file=sys.stderr)
                return 2
        if args.record:
            try:
                summary = _walk_recorded(cfg, args.record, policy, sys.stderr if args.json else sys.stdout)
            except (ValueError, OSError) as exc:
                print(f"pushlab walk: --record: {exc}", file=sys.stderr)
                return 2
        else:
            summary = run_episode(cfg, policy).summary()
    if args.json:
        print(json.dumps(summary))
    else:
        print(format_summary(summary))
    return 0


def _walk_recorded(cfg: EpisodeConfig, path: str, policy, out) -> dict:
    """Run the episode through the recorder's core into ``path``; its summary as published."""
    from pushlab.recorder.offline import record_episode

    closed = record_episode(cfg, path, push_level_policy=policy)
    print(f"recorded {closed.path}; open it with `pushlab view {closed.path}`", file=out)
    summary = dict(closed.summary or {})
    summary.pop("schema", None)
    summary.pop("robot", None)
    return summary


def format_summary(s: dict) -> str:
    lines = [
        f"gait {s['gait']} at {s['speed_mps']:.2f} m/s, seed {s['seed']}: "
        + ("FELL" if s["fell"] else "walked")
        + f" {s['steps_completed']}/{s['steps_planned']} steps, {s['distance_m']:.2f} m in {s['sim_time_s']:.1f} s sim"
        + f" ({s['wall_time_s']:.2f} s wall, {s['sim_time_s'] / max(s['wall_time_s'], 1e-9):.0f}x real time)",
        f"ZMP in the safe region {100 * s['zmp_in_support_ratio']:.1f} % of ticks, "
        f"tracking RMS {1000 * (s['zmp_tracking_rms_m'] or 0):.1f} mm",
    ]
    est = s.get("estimation") or {}
    if est.get("com_vel_rms_mps") is not None:
        lines.append(f"{s.get('sensors', '?')} sensors: estimate RMS COM velocity {est['com_vel_rms_mps']:.4f} m/s, "
                     f"tilt {est['tilt_rms_rad']:.4f} rad, orientation {est['orientation_rms_rad']:.4f} rad")
    for p in s["pushes"]:
        extra = ""
        if "strategy" in p:
            extra = f", strategy {p['strategy']}, {'recovered' if p.get('recovered') else 'not recovered'}"
        lines.append(
            f"push {p['level']} at {p['time_s']:.2f} s, {p['angle_deg']:.0f} deg: impulse {p['impulse_ns']:.2f} N s, "
            f"COM dv {p['delta_v_mps']:.3f} m/s{extra}"
        )
    lines.append(f"trajectory sha256 {s['trajectory_sha256']}")
    return "\n".join(lines)


def _boundary(args: argparse.Namespace) -> int:
    if args.phases < 1:
        print("pushlab boundary: --phases must be >= 1", file=sys.stderr)
        return 2
    if (args.compare or args.compare_layout) and not args.plot:
        print("pushlab boundary: --compare and --compare-layout draw a picture: give --plot FILE.png", file=sys.stderr)
        return 2
    try:
        compare, layout = _boundary_compare(args)  # checked before a long measurement starts
        result = _boundary_result(args)
    except (ValueError, OSError) as exc:
        print(f"pushlab boundary: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result) if args.json else format_boundary(result))
    if not args.plot:
        return 0
    from pushlab.analysis.boundary_plot import plot_boundary

    try:
        path = plot_boundary(result, args.plot, compare, layout)
    except OSError as exc:
        print(f"pushlab boundary: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _boundary_compare(args: argparse.Namespace) -> tuple[dict | None, str]:
    """The ``--compare`` result (None without one) and the checked ``--compare-layout``."""
    if not args.plot:
        return None, ""
    from pushlab.analysis.boundary_plot import LAYOUTS, load_result

    layout = args.compare_layout or LAYOUTS[0]
    if layout not in LAYOUTS:
        raise ValueError(f"--compare-layout must be one of {', '.join(LAYOUTS)}: {layout!r}")
    return (load_result(args.compare) if args.compare else None), layout


def _boundary_result(args: argparse.Namespace) -> dict:
    """The saved result of ``--from-json``, or a new measurement."""
    if args.from_json:
        from pushlab.analysis.boundary_plot import load_result

        return load_result(args.from_json)
    from pushlab.analysis.boundary import boundary

    return boundary(args.gait, args.direction, args.phases, args.workers, args.sensors)


def format_boundary(result: dict) -> str:
    lines = [
        f"gait {result['gait']}, push at {result['direction_deg']:.0f} deg, {result['phases']} phases, "
        f"{result['sensors']} sensors (COM dv, m/s)",
        "analytic (walking, min over phases): " + ", ".join(f"{k} {v:.3f}" for k, v in result["analytic"].items()),
        "measured (min over phases):          " + ", ".join(f"{k} {v:.3f}" for k, v in result["measured"].items()),
    ]
    for level, cal in result.get("levels", {}).items():
        bands = ", ".join(f"{k} {n}" for k, n in cal["phases_per_band"].items() if n)
        lines.append(f"level {level}: COM dv {cal['dv_mps']:.3f} m/s, phases per analytic band: {bands}")
    return "\n".join(lines)


COMPARE_TIMES_S = (2.0, 2.2, 2.4, 2.6, 2.8)  # five phases of a step of the default gait


def compare_strategy_choice(models: str, gait: str = DEFAULT_GAIT, steps: int = 12, task: str | None = None) -> dict:
    """Recovered pushes (each level at five phases, from behind) with each strategy choice, what
    the model predicted and how long after the push's start it was asked (ms)."""
    from pushlab.analysis.level_policy import DEFAULT_POLICY_TASK, push_level_policy
    from pushlab.episode.runner import Episode

    task = task or DEFAULT_POLICY_TASK
    policy = push_level_policy(models, task=task)
    out: dict = {"gait": gait, "model_id": policy.model_id, "policy_task": task, "analytic": {}, "classifier": {},
                 "predicted": {}, "query_after_push_ms": []}
    for level in PUSH_LEVEL_NAMES:
        for name, pol in (("analytic", None), ("classifier", policy)):
            ok = 0
            for t in COMPARE_TIMES_S:
                ep = Episode(EpisodeConfig(gait=gait, steps=steps, pushes=[PushSpec(level, t, 0.0)]), pol)
                r = ep.run()
                ok += bool(r.summary()["pushes"][0]["recovered"])
                if pol is not None:
                    first = ep.controller.predicted_levels[:1]
                    out["predicted"].setdefault(level, []).extend(lv for _, _, lv in first)
                    out["query_after_push_ms"].extend(1e3 * (tq - t) for tq, _, _ in first)
            out[name][level] = ok
    for name in ("analytic", "classifier"):
        out[name]["total"] = sum(out[name][lv] for lv in PUSH_LEVEL_NAMES)
    out["trials_per_level"] = len(COMPARE_TIMES_S)
    return out


def _compare_choice(args: argparse.Namespace) -> int:
    try:
        result = compare_strategy_choice(args.models, args.gait, args.steps, args.policy_task)
    except (ValueError, OSError) as exc:
        print(f"pushlab compare-strategy-choice: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    n = result["trials_per_level"]
    print(f"recovered pushes of {n} per level ({result['gait']}, {result['policy_task']} model {result['model_id']})")
    for name in ("analytic", "classifier"):
        print(f"  {name:10s} " + ", ".join(f"{k} {v}" for k, v in result[name].items()))
    lat = result["query_after_push_ms"]
    if lat:
        print(f"  the model was asked {min(lat):.0f}-{max(lat):.0f} ms after the push started "
              f"(median {sorted(lat)[len(lat) // 2]:.0f})")
    return 0
