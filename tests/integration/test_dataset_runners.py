"""Dataset generation on real episodes: the local pool, resume (damaged and foreign files), and a
dask.distributed LocalCluster on loopback give the same rows; an interrupted or killed
``dataset generate`` leaves no worker running."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas
import pyarrow.dataset
import pytest

from pushlab.analysis.dataset.generate import generate
from pushlab.analysis.dataset.store import MANIFEST, read_manifest, read_rows
from pushlab.analysis.features import SENSED_FLOAT_COLUMNS
from pushlab.vocabulary import Region
from tests.helpers.child_guard import cmdline, descendants, running
from tests.helpers.waiting import wait_until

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
    assert (m["written"], m["skipped"], m["status"]) == (2, 0, "complete")
    damaged = local / "trials" / "trial-000001.parquet"
    damaged.write_bytes(damaged.read_bytes()[:-200])  # truncated (a disk that filled up, a bad copy)
    stray = local / "trials" / "trial-abc.parquet"
    stray.write_bytes((local / "trials" / "trial-000000.parquet").read_bytes())
    m = generate("push", local, N, seed=5, workers=2, progress=False)  # resume: the new trials and the damaged one
    assert (m["written"], m["skipped"], m["rows"]) == (N - 1, 1, N)
    assert m["rerun"] == [1] and m["ignored_files"] == ["trials/trial-abc.parquet"]
    assert sorted(r["trial"] for r in read_rows(local)) == list(range(N))  # the stray copy of trial 0 is not read
    stray.unlink()  # not ours: a generic Parquet reader would read it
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


def _generate_cli(out, workers: int = 2) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pushlab.cli", "dataset", "generate", "--kind", "gait", "--out", str(out),
         "--trials", "6", "--workers", str(workers), "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )


def _cpu_s(pid: int) -> float:
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0.0
    f = raw[raw.rindex(")") + 2 :].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _running_workers(parent: int, n: int) -> list[int]:
    """The pool's worker pids once ``n`` of them have worked (0.5 s of CPU each: loading the
    simulator), else []."""
    pids = [c for c in descendants(parent) if "spawn_main" in cmdline(c)]
    return pids if len(pids) >= n and all(_cpu_s(c) >= 0.5 for c in pids) else []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_an_interrupted_or_killed_generate_leaves_no_worker(tmp_path, sig):
    proc = _generate_cli(tmp_path)
    try:
        assert wait_until(lambda: _running_workers(proc.pid, 2), timeout=60), "the pool never started"
        family = descendants(proc.pid)  # workers and the pool's helpers; after the kill they are reparented
        assert len(family) >= 2
        proc.send_signal(sig)
        rc = proc.wait(timeout=30)
        assert wait_until(lambda: not any(running(p) for p in family), timeout=5.0), [
            cmdline(p) for p in family if running(p)
        ]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if sig == signal.SIGTERM:  # the run stopped its workers and said so
        assert rc == 128 + signal.SIGTERM, proc.stderr.read().decode()[-2000:]
        m = read_manifest(tmp_path)
        assert m["status"] == "failed" and m["error"] == "interrupted by SIGTERM"
    else:
        assert rc == -signal.SIGKILL
        assert read_manifest(tmp_path)["status"] == "running"  # nobody could mark it
    proc.stderr.close()
