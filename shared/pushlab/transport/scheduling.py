"""Realtime scheduling of a service process: a SCHED_FIFO priority and a CPU set.

``pushlab serve sim|controller|router --realtime-priority N [--cpus 0,1]`` (or the environment:
``PUSHLAB_RT_PRIORITY``, ``PUSHLAB_CPUS``) applies it before the Zenoh session opens, so Zenoh's
own threads (which carry the samples) inherit it. Under SCHED_FIFO the loop never spins
(``zenoh_loop.set_default_wait``): a spinning FIFO task would keep every ordinary task, the
router's threads included, off its core; it naps in steps of ``NAP_MIN_S`` (50 us) while traffic
is recent, and each wake-up is prompt because a FIFO task preempts ordinary ones. Needs
CAP_SYS_NICE (root, or ``ulimit -r``); without it the service refuses to start with the reason.
Linux only.

Under any scheduler, a sim or controller service freezes what it has loaded out of the garbage
collector's scans just before it says it is ready (``freeze_loaded``): a full collection then
scans only what the episodes made (about 1 ms, against 20-40 ms with the modules' objects).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass

ENV_PRIORITY = "PUSHLAB_RT_PRIORITY"
ENV_CPUS = "PUSHLAB_CPUS"
MAX_PRIORITY = 99


def parse_cpus(text: str) -> tuple[int, ...]:
    """``"0,1"`` or ``"0-3"`` (and mixes) as a sorted tuple of CPU numbers; ``""`` is none."""
    cpus: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"CPU list must look like 0,1 or 0-3: {text!r}") from None
        if a < 0 or b < a:
            raise ValueError(f"bad CPU range {part!r}")
        cpus.update(range(a, b + 1))
    return tuple(sorted(cpus))


@dataclass(frozen=True)
class Scheduling:
    """How a service process is scheduled: ``priority`` 0 is the ordinary scheduler."""

    priority: int = 0
    cpus: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= MAX_PRIORITY:
            raise ValueError(f"realtime priority must be 0 (off) to {MAX_PRIORITY}, got {self.priority}")

    @classmethod
    def from_args(cls, args: argparse.Namespace, env: Mapping[str, str] | None = None) -> Scheduling:
        env = os.environ if env is None else env
        priority = getattr(args, "realtime_priority", None)
        cpus = getattr(args, "cpus", None)
        try:
            priority = int(env.get(ENV_PRIORITY, "0")) if priority is None else priority
        except ValueError:
            raise ValueError(f"{ENV_PRIORITY} must be an integer: {env.get(ENV_PRIORITY)!r}") from None
        return cls(priority, parse_cpus(env.get(ENV_CPUS, "") if cpus is None else cpus))

    def to_env(self) -> dict[str, str]:
        """The environment that gives a child service this scheduling."""
        return {ENV_PRIORITY: str(self.priority), ENV_CPUS: ",".join(map(str, self.cpus))}

    def apply(self) -> None:
        """Schedule this process (and the threads it starts from now on) as asked."""
        from pushlab.transport import zenoh_loop

        try:
            if self.cpus:
                os.sched_setaffinity(0, self.cpus)
            if self.priority:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except PermissionError:
            raise PermissionError(f"SCHED_FIFO priority {self.priority} needs CAP_SYS_NICE (root or "
                                  "`ulimit -r`)") from None
        except OSError as exc:
            raise OSError(f"cannot schedule on CPUs {self.cpus}: {exc}") from None
        if self.priority:
            zenoh_loop.set_default_wait(0.0, zenoh_loop.NAP_MIN_S)


def freeze_loaded() -> None:
    """Move every object alive now (modules, the model, the core) out of the collector's scans
    for good: a service calls it once its code and data are loaded, before it says it is ready."""
    gc.collect()
    gc.freeze()


def apply_from_args(args: argparse.Namespace, service: str) -> Scheduling:
    """Apply ``--realtime-priority`` / ``--cpus`` (or their environment); exit 2 with the reason
    when they cannot be."""
    try:
        sched = Scheduling.from_args(args)
        sched.apply()
    except (ValueError, OSError) as exc:
        print(f"pushlab serve {service}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    return sched


def add_scheduling_args(parser: argparse.ArgumentParser) -> None:
    """``--realtime-priority N --cpus LIST`` (defaults from ``PUSHLAB_RT_PRIORITY`` / ``PUSHLAB_CPUS``)."""
    g = parser.add_argument_group("scheduling")
    g.add_argument("--realtime-priority", type=int, default=None, metavar="N",
                   help=f"SCHED_FIFO priority 1-{MAX_PRIORITY} for this process (0: ordinary; "
                        f"default ${ENV_PRIORITY} or 0); needs CAP_SYS_NICE")
    g.add_argument("--cpus", default=None, metavar="LIST",
                   help=f"run on these CPUs only, e.g. 1 or 0-1 (default ${ENV_CPUS} or all)")


__all__ = ["ENV_CPUS", "ENV_PRIORITY", "Scheduling", "add_scheduling_args", "apply_from_args", "freeze_loaded",
           "parse_cpus"]
