"""The control lease of one robot: which controller may command it, and the key that proves it.

One controller at a time holds the lease: the earliest present controller token serving this
robot (its own or ``--all``, ``ControllerPresence``) that has not released it. A new holder gets
a new epoch and a fresh random key; the key leaves the sim only in the reply to the holder's own
lease query (a Zenoh ``get`` reply goes to the querier alone), after the querier proved it is
that instance (``auth.proves``: its secret hashes to the token's instance id). States are sealed
with the key, and only commands sealed with it are taken (``inputs.accept_command``).

The lease moves when its holder's token goes (loss) or when the holder releases it (explicit
hand-over: ``{"op": "release"}``, optionally ``"to"`` a present instance). Pure bookkeeping, no
Zenoh: ``verbs.py`` serves the queryable.
"""

from __future__ import annotations

from dataclasses import dataclass

from pushlab.sim.presence import ControllerPresence
from pushlab.transport import auth


@dataclass
class Grant:
    holder: str  # instance id
    epoch: int
    key: bytes
    claimed: bool = False  # the holder fetched its key


class ControlLease:
    """The lease of one robot among the present controllers."""

    def __init__(self, presence: ControllerPresence):
        self.presence = presence
        self.grant: Grant | None = None
        self.epoch = 0
        self.released: set[str] = set()  # instances that gave the lease away (not chosen again)

    @property
    def key(self) -> bytes | None:
        return None if self.grant is None else self.grant.key

    def holder(self) -> str | None:
        return None if self.grant is None else self.grant.holder

    def update(self, prefer: str | None = None) -> bool:
        """Re-check the holder against the present tokens; True when the lease moved."""
        present = self.presence.instances()
        self.released &= set(present)
        g = self.grant
        if g is not None and g.holder in present and g.holder not in self.released:
            return False
        choice = prefer if prefer in present else next((i for i in present if i not in self.released), None)
        if choice is None:
            moved = g is not None
            self.grant = None
            return moved
        self.epoch += 1
        self.grant = Grant(choice, self.epoch, auth.new_key())
        return True

    def claim(self, instance: str) -> Grant | None:
        """The grant, if ``instance`` (already proven) holds the lease; an instance that had
        released it asks for it again by claiming (it is chosen when the lease is free)."""
        if instance in self.released:
            self.released.discard(instance)
            self.update()
        g = self.grant
        if g is None or g.holder != instance:
            return None
        g.claimed = True
        return g

    def release(self, instance: str, to: str | None = None) -> bool:
        """The holder gives the lease away (to ``to`` if present); True when it moved."""
        g = self.grant
        if g is None or g.holder != instance:
            return False
        self.released.add(instance)
        return self.update(prefer=to)

    def binding(self) -> tuple[int | None, str | None]:
        """``(epoch, holder)`` of the current grant (what a run is driven under)."""
        g = self.grant
        return (None, None) if g is None else (g.epoch, g.holder)

    def lost(self, epoch: int | None, holder: str | None) -> str | None:
        """Why a run driven under ``(epoch, holder)`` lost the lease, or None while it holds."""
        g = self.grant
        if g is not None and g.epoch == epoch:
            return None
        return "lease handed over" if holder in self.presence.instances() else "controller lost (liveliness)"

    def status(self) -> dict:
        g = self.grant
        return {"holder": None if g is None else g.holder, "epoch": self.epoch,
                "claimed": bool(g and g.claimed)}
