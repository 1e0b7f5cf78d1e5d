"""The classifier service's one configuration: environment first, then the flags of
``pushlab serve classifier`` on top (a flag given on the command line wins).

Every field reads ``PUSHLAB_CLASSIFIER_<FIELD>`` (``PUSHLAB_CLASSIFIER_PORT=8001``,
``PUSHLAB_CLASSIFIER_ZENOH=false``, lists as JSON: ``PUSHLAB_CLASSIFIER_ZENOH_LISTEN='["tcp/127.0.0.1:7461"]'``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from pushlab.classifier.limits import DEFAULT_MAX_BODY, MAX_JSON_DEPTH
from pushlab.transport.zenoh_config import MODES, ZenohOptions

ENV_PREFIX = "PUSHLAB_CLASSIFIER_"

#: ``serve classifier`` flag destination -> Settings field; a flag left at None was not given.
_FLAG_FIELDS: dict[str, str] = {
    "host": "host",
    "port": "port",
    "models": "models",
    "max_body": "max_body",
    "mode": "zenoh_mode",
    "listen": "zenoh_listen",
    "connect": "zenoh_connect",
    "config": "zenoh_config",
}


class Settings(BaseSettings):
    """Where the service listens, which model store it serves, its limits, who may train and
    promote, and its Zenoh edge."""

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="ignore")

    host: str = "127.0.0.1"
    port: int = 8000
    models: Path = Path("models")  # the model store folder
    max_body: int = Field(DEFAULT_MAX_BODY, gt=0)  # bytes; larger requests get 413
    max_json_depth: int = Field(MAX_JSON_DEPTH, gt=0)  # nesting of a request body; deeper gets 422
    limit_concurrency: int = Field(256, gt=0)  # connections + tasks uvicorn holds; past it: 503
    timeout_keep_alive: int = Field(5, gt=0)  # s an idle connection (new or between requests) stays open
    timeout_request: float = Field(10.0, gt=0)  # s from a request's first byte to its last (slowloris)
    max_header_bytes: int = Field(16 * 1024, gt=0)  # request line + headers; larger: 400
    # Bearer token of ``POST /v1/models`` and ``POST /v1/models/{id}/promote``; None: both are off.
    # Environment only (a flag would show it in ``ps``).
    token: SecretStr | None = None
    data_root: Path = Path("data")  # training reads datasets only inside this folder
    max_queued_jobs: int = Field(2, ge=0)  # training jobs waiting behind the running one; past it: 429
    zenoh: bool = True  # also serve ``pushlab/classifier/<task>`` queryables
    zenoh_mode: str | None = None  # one of zenoh_config.MODES; None: zenoh's default (peer)
    zenoh_listen: list[str] = []
    zenoh_connect: list[str] = []
    zenoh_config: str | None = None  # a zenoh JSON5 file (default: $ZENOH_CONFIG)
    zenoh_multicast_scouting: bool = False

    @field_validator("zenoh_mode")
    @classmethod
    def _known_mode(cls, mode: str | None) -> str | None:
        if mode is not None and mode not in MODES:
            raise ValueError(f"zenoh_mode {mode!r} is not one of {list(MODES)}")
        return mode

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> Settings:
        """The environment's settings with the flags that were given on top."""
        given: dict[str, Any] = {}
        for dest, name in _FLAG_FIELDS.items():
            value = getattr(args, dest, None)
            if value is not None:
                given[name] = value
        if getattr(args, "no_zenoh", False):
            given["zenoh"] = False
        if getattr(args, "multicast_scouting", False):
            given["zenoh_multicast_scouting"] = True
        return cls(**given)

    def zenoh_options(self) -> ZenohOptions | None:
        """The Zenoh session options, or None for REST only."""
        if not self.zenoh:
            return None
        return ZenohOptions(
            mode=self.zenoh_mode, listen=list(self.zenoh_listen), connect=list(self.zenoh_connect),
            config=self.zenoh_config, multicast_scouting=self.zenoh_multicast_scouting,
        )
