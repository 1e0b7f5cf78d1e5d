"""The secure profile (deploy/zenoh/router.json5 + client.json5) through the Python router, live:
mutual TLS with certificates made by deploy/zenoh/make-certs.sh into tmp_path, access control
per identity. The episode runs (the in-process hash) with the sim and controller identities; a
viewer sees the streams but cannot start, push, command or pose as a controller; a client
without a certificate (plain TCP, or TLS without a client certificate) cannot connect."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import zenoh
from zenoh_client import Collector, Proc, free_port, query, wait_token

from tests.helpers.walk_reference import walk_json

pytestmark = [pytest.mark.timeout(180),
              pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl not installed")]

ROOT = Path(__file__).resolve().parents[2]
ZENOH_DIR = ROOT / "deploy" / "zenoh"
R = "r1"
ARGS = ("--gait", "normal", "--steps", "2", "--seed", "6", "--push", "low@0.8")
REQUEST = {"gait": "normal", "steps": 2, "seed": 6, "pushes": [{"level": "low", "time_s": 0.8}]}


def configs(tmp: Path, port: int) -> dict[str, Path]:
    """The deploy files with the certificates in ``tmp`` and the router on loopback."""
    certs = tmp / "tls"
    subprocess.run(["sh", str(ZENOH_DIR / "make-certs.sh"), str(certs), "localhost"], check=True,
                   capture_output=True, timeout=60)
    router = (ZENOH_DIR / "router.json5").read_text()
    router = router.replace("/etc/zenoh/tls/", f"{certs}/").replace('"tls/zenoh:7447"', f'"tls/127.0.0.1:{port}"')
    out = {"router": tmp / "router.json5"}
    out["router"].write_text(router)
    client = (ZENOH_DIR / "client.json5").read_text().replace('"tls/zenoh:7447"', f'"tls/localhost:{port}"')
    for ident in ("sim", "controller", "operator", "viewer"):
        text = client.replace("/etc/zenoh/tls/identity", f"{certs}/{ident}").replace("/etc/zenoh/tls/", f"{certs}/")
        out[ident] = tmp / f"{ident}.json5"
        out[ident].write_text(text)
    return out


def open_as(path: Path, timeout_ms: int = 5000) -> zenoh.Session:
    conf = zenoh.Config.from_file(str(path))
    conf.insert_json5("connect/timeout_ms", str(timeout_ms))
    return zenoh.open(conf)


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("zenoh-secure")
    port = free_port()
    conf = configs(tmp, port)
    procs = [Proc("router", "router", "--config", str(conf["router"]), log_dir=str(tmp))]
    procs[0].ready()
    procs += [Proc("sim", "sim", "--robot", R, "--config", str(conf["sim"]), log_dir=str(tmp)),
              Proc("controller", "controller", "--robot", R, "--config", str(conf["controller"]), log_dir=str(tmp))]
    try:
        for p in procs[1:]:
            p.ready()
        yield conf, port, {p.name: p for p in procs}
    finally:
        codes = {p.name: p.stop() for p in reversed(procs)}
    assert set(codes.values()) == {0}, codes


def test_the_secure_profile_runs_episodes_and_keeps_each_identity_to_its_job(secure):
    conf, _, procs = secure
    reference = walk_json(*ARGS)
    with open_as(conf["operator"]) as operator, open_as(conf["viewer"]) as viewer:
        seen, ops = Collector(), Collector()
        viewer.declare_subscriber(f"pushlab/{R}/**", seen)
        operator.declare_subscriber(f"pushlab/{R}/**", ops)
        wait_token(viewer, f"pushlab/@live/sim/{R}")  # liveliness passes the access control
        wait_token(viewer, "pushlab/@live/controller/**")

        # a viewer may not start, push, stop, reset, ask for the lease, command or pose as a controller
        for verb in ("start", "push", "stop", "reset"):
            assert query(viewer, f"pushlab/{R}/control/{verb}", json.dumps({"gait": "normal"}), timeout=2.0) == []
        assert query(viewer, f"pushlab/{R}/lease", b"{}", timeout=2.0) == []
        fake = viewer.liveliness().declare_token(f"pushlab/@live/controller/{'f' * 16}/{R}")

        [(ok, body)] = query(operator, f"pushlab/{R}/control/start", json.dumps(REQUEST))
        assert ok, body
        ep = body["episode"]
        m = seen.wait_for(lambda m: m.key.endswith("/state") and m.obj.get("episode") == ep, 30, "a state")
        limp = {**m.obj, "kp": [0.0] * 12, "kd": [0.0] * 12}
        with open_as(conf["controller"]) as rogue_controller:  # a certified controller may not forge states
            for _ in range(50):
                viewer.put(f"pushlab/{R}/command", json.dumps(limp))
                viewer.put(f"pushlab/{R}/state", json.dumps({**m.obj, "seq": 10**9}))
                rogue_controller.put(f"pushlab/{R}/state", json.dumps({**m.obj, "seq": 10**9 + 1}))
        summary = seen.wait_for(lambda m: m.key.endswith("/episode") and m.obj.get("episode_id") == ep, 90,
                                "the episode summary").obj
        assert summary["trajectory_sha256"] == reference["trajectory_sha256"] and summary["end_reason"] == "done"
        assert query(viewer, f"pushlab/{R}/control/push", json.dumps({"level": "low"}), timeout=2.0) == []
        status = seen.wait_for(lambda m: m.key.endswith("/status") and m.obj.get("role") == "sim"
                               and m.wall > time.monotonic() - 0.2, 5, "sim status").obj
        fake.undeclare()
    # nothing of the viewer's reached the sim: its only controller is the real one, no command dropped
    assert status["controllers"] == 1 and status["lease"]["claimed"] is True
    assert f"pushlab/{R}/command" not in status["dropped"]["by_key"], status["dropped"]
    assert summary["dropped"]["total"] == 0 and summary["lease"]["holder"] == status["lease"]["holder"]
    viewer_puts = [m for m in ops.msgs if m.key.endswith("/command") and m.obj and m.obj.get("kp") == [0.0] * 12]
    assert viewer_puts == []  # the router dropped them: no subscriber saw one
    assert not [m for m in ops.msgs if m.key.endswith("/state") and m.obj and m.obj["seq"] >= 10**9]
    assert all(p.alive() for p in procs.values())


def test_a_client_without_a_certificate_cannot_connect(secure, tmp_path):
    conf, port, _ = secure
    plain = zenoh.Config()
    for k, v in (("mode", '"client"'), ("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"])),
                 ("listen/endpoints", "[]"), ("scouting/multicast/enabled", "false"), ("connect/timeout_ms", "3000")):
        plain.insert_json5(k, v)
    with pytest.raises(zenoh.ZError):
        zenoh.open(plain)  # the TLS port does not speak plain TCP, and there is no TCP listener
    text = Path(conf["viewer"]).read_text()
    no_cert = "\n".join(line for line in text.splitlines()
                        if "connect_certificate" not in line and "connect_private_key" not in line)
    (tmp_path / "anon.json5").write_text(no_cert.replace("enable_mtls: true", "enable_mtls: false"))
    with pytest.raises(zenoh.ZError):
        open_as(tmp_path / "anon.json5", 3000)  # TLS without a client certificate: refused
    other = tmp_path / "other-ca"
    subprocess.run(["sh", str(ZENOH_DIR / "make-certs.sh"), str(other), "localhost"], check=True,
                   capture_output=True, timeout=60)
    forged = text.replace(str(Path(conf["viewer"]).parent / "tls" / "viewer"), str(other / "operator"))
    assert str(other / "operator") in forged
    (tmp_path / "forged.json5").write_text(forged)
    with pytest.raises(zenoh.ZError):
        open_as(tmp_path / "forged.json5", 3000)  # an "operator" certificate from another CA: refused
    assert os.stat(Path(conf["viewer"]).parent / "tls" / "operator-key.pem").st_mode & 0o077 == 0
