"""The model store is untrusted input: a malformed or planted model is skipped with its reason,
listed as invalid, never stops the service and never becomes the default; the default is what
the promotion file names; nothing outside the store is followed."""

from __future__ import annotations

import json
import logging
import os

import numpy as np
import pytest
from fastapi.testclient import TestClient

from pushlab.analysis.model_store import ARRAYS, MODEL_JSON, PROMOTED, InvalidModel, ModelStore
from pushlab.classifier.api import create_app
from pushlab.classifier.registry import ModelRegistry
from pushlab.classifier.settings import Settings
from tests.unit.test_classifier_model import make_model

GOOD = "gait-v001-abc"


def _edit_json(store: ModelStore, mid: str, text: str) -> None:
    (store.root / mid / MODEL_JSON).write_text(text)


def _edit_arrays(store: ModelStore, mid: str, **arrays) -> None:
    p = store.root / mid / ARRAYS
    with np.load(p, allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    a.update(arrays)
    with open(p, "wb") as f:
        np.savez(f, **a)


def _desc(store: ModelStore, mid: str) -> dict:
    return json.loads((store.root / mid / MODEL_JSON).read_text())


BAD_JSON = {"list": "[]", "null": "null", "truncated": '{"id": "gait-v002', "deep": "[" * 5000 + "]" * 5000}


@pytest.fixture
def store(tmp_path):
    s = ModelStore(tmp_path / "models")
    s.save(make_model(GOOD))
    s.promote(s.load(GOOD))
    return s


def _bad(store: ModelStore, name: str, mid: str = "gait-v002-bad") -> None:
    """Plant one kind of broken model ``mid`` (a copy of a good one, then damaged)."""
    store.save(make_model(mid, "2099-01-01T00:00:00.000+00:00"))
    d = _desc(store, mid)
    if name in BAD_JSON:
        _edit_json(store, mid, BAD_JSON[name])
    elif name == "created int":
        _edit_json(store, mid, json.dumps(d | {"created": 5}))
    elif name == "id mismatch":
        _edit_json(store, mid, json.dumps(d | {"id": GOOD}))
    elif name == "truncated npz":
        p = store.root / mid / ARRAYS
        p.write_bytes(p.read_bytes()[:100])
    elif name == "wrong shape":
        _edit_arrays(store, mid, centroids=np.zeros((3, 5)))
    elif name == "nan centroid":
        _edit_arrays(store, mid, centroids=np.array([[np.nan, 0.0], [3.0, 0.0], [0.0, 3.0]]))
    elif name == "zero scale":
        _edit_arrays(store, mid, scale=np.zeros(2))
    elif name == "index out of range":
        _edit_arrays(store, mid, feature_index=np.array([2, 7]))
    elif name == "object array":
        _edit_arrays(store, mid, mean=np.array(["1", "2"]))
    else:
        raise AssertionError(name)


CASES = [*BAD_JSON, "created int", "id mismatch", "truncated npz", "wrong shape", "nan centroid", "zero scale",
         "index out of range", "object array"]


@pytest.mark.parametrize("name", CASES)
def test_a_bad_model_is_skipped_with_its_reason(store, name, caplog):
    _bad(store, name)
    with pytest.raises(InvalidModel):
        store.load("gait-v002-bad")
    reg = ModelRegistry(store)
    with caplog.at_level(logging.WARNING, logger="pushlab.classifier"):
        assert reg.reload() == 1
    assert "gait-v002-bad" in reg.invalid and "gait-v002-bad" in caplog.text
    assert reg.defaults() == {"gait": GOOD}  # the planted model (created 2099) is not the default


def test_the_service_starts_and_lists_invalid_models(store):
    for i, name in enumerate(CASES):
        _bad(store, name, f"gait-v1{i:02d}-bad")
    app = create_app(Settings(models=store.root, zenoh=False))
    with TestClient(app) as c:
        assert c.get("/readyz").status_code == 200
        listed = c.get("/v1/models").json()
        assert [m["id"] for m in listed["models"]] == [GOOD] and listed["defaults"] == {"gait": GOOD}
        assert len(listed["invalid"]) == len(CASES) and all(x["reason"] for x in listed["invalid"])
        r = c.post("/v1/classify", json={"task": "gait", "features": [[1.0, 0.0]]})
        assert r.status_code == 200 and r.json()["model_id"] == GOOD
        assert c.get("/v1/models/gait-v100-bad").status_code == 404


def test_newest_is_not_the_default_promotion_is(tmp_path):
    s = ModelStore(tmp_path)
    s.save(make_model(GOOD))
    s.save(make_model("gait-v002-new", "2099-01-01T00:00:00.000+00:00"))
    reg = ModelRegistry(s)
    reg.reload()
    assert reg.defaults() == {} and not reg.ready  # nothing promoted: no default
    s.promote(s.load(GOOD))
    reg.reload()
    assert reg.defaults() == {"gait": GOOD}
    reg.promote("gait-v002-new")
    assert json.loads((tmp_path / PROMOTED).read_text()) == {"gait": "gait-v002-new"}
    assert ModelRegistry(s).reload() == 2


@pytest.mark.parametrize("text", ["[]", "null", '{"gait": 5}', "{", '{"gait": "nope"}'])
def test_a_bad_promotion_file_means_no_default_not_a_crash(store, text):
    (store.root / PROMOTED).write_text(text)
    reg = ModelRegistry(store)
    assert reg.reload() == 1 and reg.defaults() == {}


def test_nothing_outside_the_store_is_followed(tmp_path, store):
    outside = ModelStore(tmp_path / "elsewhere")
    outside.save(make_model("gait-v009-out"))
    os.symlink(outside.root / "gait-v009-out", store.root / "gait-v009-out")  # a symlinked folder
    store.save(make_model("gait-v010-lnk"))
    inner = store.root / "gait-v010-lnk"
    (inner / ARRAYS).unlink()
    os.symlink(outside.root / "gait-v009-out" / ARRAYS, inner / ARRAYS)  # a symlinked file
    reg = ModelRegistry(store)
    assert reg.reload() == 1
    assert "symlink" in reg.invalid["gait-v009-out"] and "symlink" in reg.invalid["gait-v010-lnk"]
    (store.root / PROMOTED).unlink()
    os.symlink(outside.root / "x.json", store.root / PROMOTED)
    (outside.root / "x.json").write_text(json.dumps({"gait": GOOD}))
    reg.reload()
    assert reg.defaults() == {}
    for bad in ("../elsewhere/gait-v009-out", ".staging-x", "a/b", ""):
        with pytest.raises(KeyError):
            store.load(bad)


def test_a_store_root_that_is_a_symlink_is_served(tmp_path, store):
    link = tmp_path / "models-link"
    os.symlink(store.root, link)  # the configured root itself may be a link (e.g. to a volume)
    reg = ModelRegistry(ModelStore(link))
    assert reg.reload() == 1 and reg.defaults() == {"gait": GOOD}


def test_pushlab_promote(tmp_path, store, capsys):
    from pushlab.cli import build_parser

    def run(*argv: str) -> int:
        args = build_parser().parse_args(["promote", *argv, "--models", str(store.root)])
        return args.func(args)

    store.save(make_model("gait-v002-new"))
    assert run("gait-v002-new") == 0 and store.promoted() == {"gait": "gait-v002-new"}
    _bad(store, "nan centroid", "gait-v003-bad")
    assert run("gait-v003-bad") == 2 and "invalid" in capsys.readouterr().out
    assert run("nope") == 2 and store.promoted() == {"gait": "gait-v002-new"}
