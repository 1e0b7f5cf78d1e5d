"""Zenoh config building: loopback and multicast-off by default, options override."""

import argparse
import json

import pytest

from pushlab.transport.zenoh_config import (
    ZenohOptions,
    add_zenoh_args,
    build_config,
    check_loopback,
    free_port,
    loopback_endpoint,
)


def _get(conf, key):
    return json.loads(conf.get_json(key))


def test_defaults_are_loopback_and_no_multicast():
    conf = build_config(ZenohOptions(), env={})
    assert _get(conf, "scouting/multicast/enabled") is False
    assert _get(conf, "listen/endpoints") == ["tcp/127.0.0.1:0"]


def test_cli_options_override():
    p = argparse.ArgumentParser()
    add_zenoh_args(p)
    args = p.parse_args(
        ["--mode", "client", "--connect", "tcp/127.0.0.1:7001", "--listen", "tcp/127.0.0.1:7002"]
    )
    opts = ZenohOptions.from_args(args)
    conf = build_config(opts, env={})
    assert _get(conf, "mode") == "client"
    assert _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7001"]
    assert _get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7002"]
    assert opts.to_argv() == [
        "--mode", "client", "--listen", "tcp/127.0.0.1:7002", "--connect", "tcp/127.0.0.1:7001"
    ]


def test_config_file_from_env_then_flags(tmp_path):
    f = tmp_path / "z.json5"
    f.write_text('{ mode: "peer", connect: { endpoints: ["tcp/127.0.0.1:7010"] } }')
    conf = build_config(ZenohOptions(), env={"ZENOH_CONFIG": str(f)})
    assert _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7010"]
    assert _get(conf, "scouting/multicast/enabled") is False
    conf = build_config(ZenohOptions(config=str(f), mode="client"), env={})
    assert _get(conf, "mode") == "client"


def test_multicast_only_when_asked():
    conf = build_config(ZenohOptions(multicast_scouting=True), env={})
    assert _get(conf, "scouting/multicast/enabled") is True


def test_loopback_helpers():
    port = free_port()
    assert 0 < port < 65536
    assert loopback_endpoint(port) == f"tcp/127.0.0.1:{port}"
    check_loopback([loopback_endpoint(port)])
    with pytest.raises(ValueError):
        check_loopback(["tcp/0.0.0.0:7447"])
