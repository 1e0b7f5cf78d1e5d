"""Choices and defaults of the analysis commands' options, each defined here once.

A light module (no numpy, no simulator): every ``pushlab`` process builds the whole command
line, ``pushlab serve router`` as much as ``pushlab map``, and reading these from the modules
that use them (``boundary``, ``push_map``, ``level_policy``, ``features``) loaded numpy, scipy
and MuJoCo first, about 0.8 CPU-s per process. Those modules re-export them.
"""

from __future__ import annotations

#: The classifier's tasks (``pushlab train --task``).
TASKS: tuple[str, ...] = ("gait", "push", "region", "strategy")
#: Feature rankings (``pushlab train --ranking``; the first is the default).
RANKINGS: tuple[str, ...] = ("anova", "mutual_info")
#: The tasks whose models can choose the strategy in the loop.
POLICY_TASKS: tuple[str, ...] = ("push", "strategy")
#: What ``--policy-task`` means when it is not given (the push level, as before the strategy need).
DEFAULT_POLICY_TASK = POLICY_TASKS[0]
#: The planned footsteps of a boundary or map walk.
STEPS = 12
#: The bisection ends when its bracket spans this much COM velocity change (m/s, measured).
TOLERANCE_DV_MPS = 0.01
#: The pushes tried around each map cell's edge, as multiples of its largest recovered impulse.
EDGE_FACTORS: tuple[float, ...] = (0.8, 0.9, 1.0, 1.1, 1.2)
#: The footsteps a map cell's robot must walk after the push to pass.
STEPS_AFTER = 4

__all__ = ["DEFAULT_POLICY_TASK", "EDGE_FACTORS", "POLICY_TASKS", "RANKINGS", "STEPS", "STEPS_AFTER", "TASKS",
           "TOLERANCE_DV_MPS"]
