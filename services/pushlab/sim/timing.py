"""The sim worker's clocks and fault handling: its knobs and their defaults (one place, no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Timing:
    """Knobs of the clocks and of fault handling (seconds of wall time unless noted)."""

    lockstep_timeout_s: float = 2.0  # lockstep: no command this long -> degraded
    resend_s: float = 0.25  # lockstep: repeat the state this often while waiting
    deadline_fraction: float = 0.8  # realtime: a command is late after this part of the period
    degrade_after_misses: int = 20  # realtime: this many consecutive misses -> degraded
    retry_s: float = 1.0  # degraded: try a present controller again this often
    give_up_s: float = 60.0  # degraded this long -> the episode ends
