"""Which controllers serve this robot, from their liveliness tokens (in the order they appeared)."""

from __future__ import annotations

import zenoh

from pushlab.transport import keys

MAX_TOKENS = 256  # tokens tracked per robot (a flood of fake tokens cannot grow the sim)


class ControllerPresence:
    """The live controller tokens that serve ``robot`` (its own or ``--all``)."""

    def __init__(self, robot: str):
        self.robot = robot
        self.tokens: dict[str, str] = {}  # token key -> instance, oldest first
        self.new_controller = False  # a controller appeared since the last hand-over attempt

    def __bool__(self) -> bool:
        return bool(self.tokens)

    def __len__(self) -> int:
        return len(self.tokens)

    def instances(self) -> list[str]:
        """The present instances, in the order their first token appeared."""
        return list(dict.fromkeys(self.tokens.values()))

    def on_live(self, sample: zenoh.Sample) -> bool | None:
        """Track one liveliness sample: True when a controller appeared, False when one went,
        None when the token is not a controller of this robot."""
        key = str(sample.key_expr)
        try:
            instance, robot = keys.parse_controller_live_key(key)
        except ValueError:
            return None
        if robot is not None and robot != self.robot:
            return None
        if sample.kind == zenoh.SampleKind.PUT:
            if key not in self.tokens and len(self.tokens) >= MAX_TOKENS:
                return None
            self.tokens[key] = instance
            self.new_controller = True
            return True
        self.tokens.pop(key, None)
        return False
