"""Which controllers serve this robot, from their liveliness tokens."""

from __future__ import annotations

import zenoh

from pushlab.transport import keys


class ControllerPresence:
    """The live controller tokens that serve ``robot`` (its own or ``--all``)."""

    def __init__(self, robot: str):
        self.robot = robot
        self.tokens: set[str] = set()
        self.new_controller = False  # a controller appeared since the last hand-over attempt

    def __bool__(self) -> bool:
        return bool(self.tokens)

    def __len__(self) -> int:
        return len(self.tokens)

    def on_live(self, sample: zenoh.Sample) -> bool | None:
        """Track one liveliness sample: True when a controller appeared, False when one went,
        None when the token is not a controller of this robot."""
        key = str(sample.key_expr)
        try:
            _, robot = keys.parse_controller_live_key(key)
        except ValueError:
            return None
        if robot is not None and robot != self.robot:
            return None
        if sample.kind == zenoh.SampleKind.PUT:
            self.tokens.add(key)
            self.new_controller = True
            return True
        self.tokens.discard(key)
        return False
