"""Dataset generation on real episodes: the local pool, resume, and a dask.distributed
LocalCluster on loopback give the same rows."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pandas
import pyarrow.dataset
import pytest

from pushlab.analysis.dataset.generate import generate
from pushlab.analysis.dataset.store import MANIFEST, read_manifest, read_rows
from pushlab.analysis.features import SENSED_FLOAT_COLUMNS
from pushlab.vocabulary import Region

N = 4


def _same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if isinstance(ra[k], np.ndarray):
                np.testing.assert_array_equal(ra[k], rb[k], err_msg=k)
            else:
                assert ra[k] == rb[k], k


def test_the_sensor_profile_reaches_every_episode_and_is_not_mixed(tmp_path):
    from pushlab.analysis.dataset.conditions import TrialSpace

    m = generate("gait", tmp_path, 1, seed=2, space=TrialSpace(sensors="ideal"), progress=False)
    assert m["space"]["sensors"] == "ideal"
    [row] = read_rows(tmp_path)
    assert json.loads(row["config"])["sensors"] == "ideal"  # the episode ran with ideal sensors
    with pytest.raises(ValueError, match="refusing to mix in 'realistic'"):
        generate("gait", tmp_path, 2, seed=2, progress=False)


def test_pool_resume_and_dask_agree(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local"
    m = generate("push", local, 2, seed=5, workers=2, progress=False)
    assert (m["written"], m["skipped"]) == (2, 0)
    m = generate("push", local, N, seed=5, workers=2, progress=False)  # resume: only the new trials run
    assert (m["written"], m["skipped"], m["rows"]) == (N - 2, 2, N)
    with pytest.raises(ValueError, match="refusing"):
        generate("push", local, N, seed=6, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
        protocol="tcp",
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        addr = cluster.scheduler_address
        m = generate("push", tmp_path / "dask", N, seed=5, dask_scheduler=addr, progress=False)
    assert m["runner"].startswith("dask:") and m["rows"] == N
    a, b = read_rows(local), read_rows(tmp_path / "dask")
    # the folder opens as it is in any Parquet reader: the manifest's leading "_" makes readers skip it
    assert (local / MANIFEST).is_file()
    frame = pandas.read_parquet(local)
    assert sorted(frame["trial"]) == sorted(r["trial"] for r in a) and len(frame) == N
    assert pyarrow.dataset.dataset(local).count_rows() == N
    if read_manifest(local)["core_sha256"] != read_manifest(tmp_path / "dask")["core_sha256"]:
        pytest.skip("the simulator source changed while this test ran")
    _same_rows(a, b)
    assert read_manifest(local)["dataset_hash"] == read_manifest(tmp_path / "dask")["dataset_hash"]
    assert {r["push_level"] for r in a} == {"low", "medium", "medium-high", "high"}
    for r in a:
        assert r["n_ticks"] == len(r["t"]) > 100
        assert all(len(r[c]) == r["n_ticks"] for c in SENSED_FLOAT_COLUMNS)
        assert r["region"] in list(Region) and r["strategy"] in ("none", "ankle", "hip", "step")
    out = subprocess.run(
        [sys.executable, "-m", "pushlab.cli", "dataset", "export-csv", "--dataset", str(local), "--out",
         str(tmp_path / "paper.csv"), "--json"], check=True, capture_output=True, text=True,
    ).stdout
    assert json.loads(out)["lines"] == sum(r["n_ticks"] for r in a)
    with open(tmp_path / "paper.csv") as f:
        head = next(csv.reader(f))
    assert head[:3] == ["trial", "t", "left_hip_pitch"] and head[-4:] == ["zone", "gait", "push_level", "region"]
