"""Size limits of what pushlab's services accept over Zenoh, defined once.

Two layers: Zenoh itself refuses messages above ``ZENOH_MAX_MESSAGE_BYTES`` on every link of a
pushlab session (``transport/link/rx/max_message_size``, set by ``zenoh_config.build_config``;
Zenoh drops such a message without closing the link and without telling the application), and
each service checks a payload's length against ``MAX_PAYLOAD_BYTES`` before reading it (dropped
and counted as ``too_large``). Lists inside a message are bounded by ``fields.MAX_ITEMS``. The
hot streams arrive in channels of ``HOT_QUEUE`` samples, so a flood holds at most
``HOT_QUEUE * ZENOH_MAX_MESSAGE_BYTES`` of payloads before it is dropped.
"""

from __future__ import annotations

from typing import Any

#: Largest ``state`` / ``command`` / control or lease request a service reads (a state is 1.7 kB).
MAX_PAYLOAD_BYTES = 64 * 1024
#: Largest message a pushlab session's links take (Zenoh's default is 1 GiB).
ZENOH_MAX_MESSAGE_BYTES = 16 * 1024 * 1024
#: Capacity (samples) of the channels of ``state`` (controller) and ``command`` (sim).
HOT_QUEUE = 64


def payload_len(payload: Any) -> int:
    """The length of a payload (``zenoh.ZBytes``, bytes, str or None) without copying it."""
    return 0 if payload is None else len(payload)


def too_large(payload: Any, limit: int = MAX_PAYLOAD_BYTES) -> bool:
    return payload_len(payload) > limit
