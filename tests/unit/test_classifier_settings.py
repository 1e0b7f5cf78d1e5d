"""The classifier's Settings: defaults, the PUSHLAB_CLASSIFIER_* environment, and the flags of
``pushlab serve classifier`` on top of it (a given flag wins, a missing one leaves the env)."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from pushlab.classifier.limits import DEFAULT_MAX_BODY
from pushlab.classifier.settings import ENV_PREFIX, Settings
from pushlab.cli import build_parser
from pushlab.transport.zenoh_config import ZenohOptions


@pytest.fixture(autouse=True)
def clean_env(monkeypatch):
    import os

    for k in list(os.environ):
        if k.startswith(ENV_PREFIX):
            monkeypatch.delenv(k)


def from_flags(*argv: str) -> Settings:
    return Settings.from_args(build_parser().parse_args(["serve", "classifier", *argv]))


def test_defaults_are_the_old_flag_defaults():
    s = from_flags()
    assert (s.host, s.port, s.models, s.zenoh) == ("127.0.0.1", 8000, Path("models"), True)
    assert s.max_body == DEFAULT_MAX_BODY
    assert DEFAULT_MAX_BODY == 16 * 1024 * 1024
    assert s.zenoh_options() == ZenohOptions()


def test_environment_is_read(monkeypatch):
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_PORT", "8123")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_MODELS", "/tmp/m")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_MAX_BODY", "1024")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_ZENOH_LISTEN", '["tcp/127.0.0.1:7461"]')
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_ZENOH_MODE", "client")
    s = Settings()
    assert (s.port, s.models, s.max_body) == (8123, Path("/tmp/m"), 1024)
    assert s.zenoh_options() == ZenohOptions(mode="client", listen=["tcp/127.0.0.1:7461"])
    assert from_flags() == s  # no flag given: the environment stands
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_ZENOH", "false")
    assert Settings().zenoh_options() is None


def test_flags_override_the_environment(monkeypatch):
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_PORT", "8123")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_HOST", "127.0.0.2")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_ZENOH_LISTEN", '["tcp/127.0.0.1:7461"]')
    s = from_flags("--port", "9000", "--models", "elsewhere", "--max-body", "77",
                   "--listen", "tcp/127.0.0.1:7462", "--connect", "tcp/127.0.0.1:7463", "--multicast-scouting")
    assert (s.port, s.host, s.models, s.max_body) == (9000, "127.0.0.2", Path("elsewhere"), 77)
    assert s.zenoh_options() == ZenohOptions(
        listen=["tcp/127.0.0.1:7462"], connect=["tcp/127.0.0.1:7463"], multicast_scouting=True
    )
    assert from_flags("--no-zenoh").zenoh_options() is None


def test_the_demo_command_line_still_parses():
    """``pushlab demo`` starts the classifier with these flags (services/pushlab/demo/stack.py)."""
    s = from_flags("--host", "127.0.0.1", "--port", "8765", "--models", "m",
                   "--listen", "tcp/127.0.0.1:7470", "--connect", "tcp/127.0.0.1:7447")
    assert (s.host, s.port, s.models) == ("127.0.0.1", 8765, Path("m"))
    assert s.zenoh_options() == ZenohOptions(listen=["tcp/127.0.0.1:7470"], connect=["tcp/127.0.0.1:7447"])


def test_bad_values_are_refused(monkeypatch):
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_PORT", "eighty")
    with pytest.raises(ValidationError):
        Settings()
    monkeypatch.delenv("PUSHLAB_CLASSIFIER_PORT")
    monkeypatch.setenv("PUSHLAB_CLASSIFIER_ZENOH_MODE", "broker")
    with pytest.raises(ValidationError, match="broker"):
        Settings()
    with pytest.raises(SystemExit):
        from_flags("--port", "eighty")


def test_the_help_states_the_settings_defaults(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "classifier", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    d = Settings()
    for shown in (f"--host HOST default {d.host}", f"--port PORT default {d.port}", f"(default: {d.models})",
                  f"default {d.max_body // 2**20} MiB"):
        assert shown in text, shown
