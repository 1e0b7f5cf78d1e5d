"""The texts of a recording's event logs and summary document, from typed messages."""

from __future__ import annotations

from pushlab.transport.messages import EpisodeMsg, PredictionMsg, PushMsg, StatusMsg, StrategyMsg


def push_label(m: PushMsg) -> str:
    return f"{m.level} {m.impulse_ns:.2f} N s"


def push_text(m: PushMsg) -> str:
    return (f"push {m.level}: impulse {m.impulse_ns:.2f} N s, ball {m.ball_speed_mps:.2f} m/s, "
            f"COM dv {m.delta_v_mps:+.3f} m/s")


def strategy_text(m: StrategyMsg) -> str:
    return f"strategy {m.previous} -> {m.strategy}"


def prediction_text(m: PredictionMsg) -> str:
    parts = [f"{m.task}: {m.label}"]
    if m.truth is not None:
        parts.append(f"(true {m.truth})")
    if m.model_id:
        parts.append(f"model {m.model_id}")
    return "classifier " + " ".join(parts)


def status_text(m: StatusMsg) -> str:
    reason = f" ({m.degrade_reason})" if m.degrade_reason else ""
    return f"sim {m.state} / {m.health}{reason}"


def outcome_texts(s: EpisodeMsg) -> list[tuple[str, bool]]:
    """One line per push of the summary, and whether it was recovered."""
    return [(f"push {p.level}: {'recovered' if p.recovered else 'not recovered (fell)'}, strategy {p.strategy}",
             p.recovered) for p in s.pushes]


def summary_markdown(robot: str, episode: str, s: EpisodeMsg) -> str:
    lines = [f"# {robot} — episode {episode}", "",
             f"- gait **{s.gait}**, speed {s.speed_mps} m/s, {s.steps_completed}"
             f"/{s.steps_planned} steps, sim time {s.sim_time_s:.2f} s",
             f"- fell: **{s.fell}**, end: {s.end_reason or '-'}",
             f"- ZMP in support {100 * s.zmp_in_support_ratio:.1f} %, tracking RMS {s.zmp_tracking_rms_m}"]
    for p in s.pushes:
        lines.append(f"- push {p.level} at {p.time_s:.2f} s: impulse {p.impulse_ns:.2f} N s, COM dv "
                     f"{p.delta_v_mps:+.3f} m/s, strategy {p.strategy}, recovered {p.recovered}")
    lines.append(f"- trajectory sha256 `{s.trajectory_sha256[:16]}…`")
    return "\n".join(lines)
