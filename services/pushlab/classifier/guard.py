"""Who may change the service's models: a bearer token (compared in constant time) guards
training and promotion, both off when no token is configured; and the one folder training may
read datasets from."""

from __future__ import annotations

import hmac
import os
from pathlib import Path
from typing import Annotated

from fastapi import Depends, HTTPException
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from pushlab.classifier.deps import SettingsDep

_bearer = HTTPBearer(auto_error=False, description="PUSHLAB_CLASSIFIER_TOKEN")
#: Longest path component most filesystems take (bytes).
NAME_MAX = 255


async def require_token(
    settings: SettingsDep, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> None:
    if settings.token is None:
        raise HTTPException(403, "training and promotion are off: no token is configured (PUSHLAB_CLASSIFIER_TOKEN)")
    given = cred.credentials.encode() if cred is not None and cred.scheme.lower() == "bearer" else b""
    if not hmac.compare_digest(given, settings.token.get_secret_value().encode()):
        raise HTTPException(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})


TokenDep = Depends(require_token)


def dataset_under(root: Path, given: str) -> Path:
    """``given`` (relative to ``root``, or absolute) resolved, if it is inside ``root``; raises
    ValueError with the reason otherwise."""
    if "\x00" in given:
        raise ValueError("a path cannot hold a NUL byte")
    if any(len(part.encode("utf-8", "surrogatepass")) > NAME_MAX for part in given.split("/")):
        raise ValueError(f"a path component is longer than {NAME_MAX} bytes")
    base = root.resolve()
    try:
        p = (base / given).resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop, a name the OS refuses
        raise ValueError(f"the path cannot be resolved ({exc.__class__.__name__})") from None
    if not p.is_relative_to(base):
        raise ValueError(f"datasets are read only under the data root {os.fspath(root)!r}")
    return p
