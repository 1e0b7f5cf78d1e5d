"""The in-process reference of the Zenoh tests: what ``pushlab walk --json ARGS`` prints.

Run by the command line's own ``main`` in the test's process, so it is the same code and the same
numbers as ``pushlab walk`` in a subprocess (the numeric code paths are pinned here too, by
tests/conftest.py), without a process start-up per reference (about 1.2 CPU-s each).
"""

from __future__ import annotations

import contextlib
import io
import json


def walk_json(*args: str) -> dict:
    """The summary ``pushlab walk --json *args`` prints, run in this process."""
    from pushlab import cli

    if "--via-zenoh" in args:
        raise ValueError("a Zenoh walk is not a reference: run it as its own process (zenoh_client.walk_in_process)")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["walk", "--json", *args])
    assert code == 0, (args, code)
    return json.loads(out.getvalue())
