"""Health probes for containers: ``python -m pushlab.health live|http ...`` exits 0 when healthy.

- ``live --role sim --robot ID`` (or ``--role controller|recorder|router``): a liveliness token of
  that role is visible on the Zenoh network, i.e. the service is up *and* connected.
- ``http URL``: the URL answers 200 (the classifier's ``/livez`` / ``/readyz``).
Zenoh options are the services' own (``--config``, ``--connect``, ...).
"""

from __future__ import annotations

import argparse
import sys
import urllib.error
import urllib.request

from pushlab.transport import keys
from pushlab.transport.zenoh_config import ZenohOptions, add_zenoh_args, build_config

ROLES = (keys.ROLE_SIM, keys.ROLE_CONTROLLER, keys.ROLE_ROUTER, keys.ROLE_RECORDER)


def live_selector(role: str, robot: str | None = None) -> str:
    """The liveliness key (or selector) that proves ``role`` is up."""
    if role == keys.ROLE_SIM:
        if not robot:
            raise ValueError("--robot is required for --role sim")
        return keys.sim_live_key(robot)
    if role == keys.ROLE_CONTROLLER:
        return keys.controller_live_selector()
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}; one of {ROLES}")
    return f"{keys.PREFIX}/{keys.LIVE}/{role}/**"


def check_live(opts: ZenohOptions, role: str, robot: str | None, timeout: float) -> bool:
    import zenoh

    try:
        with zenoh.open(build_config(opts)) as session:
            return bool(list(session.liveliness().get(live_selector(role, robot), timeout=timeout)))
    except zenoh.ZError as exc:  # no router to connect to
        print(f"zenoh: {exc}".splitlines()[0], file=sys.stderr)
        return False


def check_http(url: str, timeout: float) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.status == 200
    except (urllib.error.URLError, OSError):
        return False


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m pushlab.health", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="probe", required=True)
    live = sub.add_parser("live", help="a liveliness token of the role is visible")
    live.add_argument("--role", choices=ROLES, required=True)
    live.add_argument("--robot", help="robot id (role sim)")
    live.add_argument("--timeout", type=float, default=3.0)
    add_zenoh_args(live, default_mode="client")
    http = sub.add_parser("http", help="the URL answers 200")
    http.add_argument("url")
    http.add_argument("--timeout", type=float, default=3.0)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.probe == "http":
        ok = check_http(args.url, args.timeout)
    else:
        ok = check_live(ZenohOptions.from_args(args), args.role, args.robot, args.timeout)
    print("ok" if ok else "unhealthy", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
