"""``pushlab walk --record``: the recorder's own core writes the episode in-process, and the file
holds what ``pushlab serve recorder`` writes for the same episode run through the services.

One short episode (2 steps, one low push), once as ``pushlab walk --record`` (the CLI's ``main``
in this process, no services) and once through router + sim + controller + recorder on loopback (lockstep, so
the same trajectory); both files are read back with ``rerun.chunk.RrdReader``.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from pushlab.episode.config import EpisodeConfig
from pushlab.recorder import layout as L
from pushlab.recorder.readback import column, entity_rows, timelines
from pushlab.world.pushes import PushSpec

pytestmark = pytest.mark.timeout(240)
R = "walker"
WALK_ARGS = ["--steps", "2", "--push", "low@1.6", "--seed", "3"]
CFG = EpisodeConfig(steps=2, pushes=[PushSpec("low", 1.6)], seed=3)


def _pushlab(*argv: str) -> tuple[int, str, str]:
    """``pushlab ARGV`` (its ``main``, in this process): exit code, stdout, stderr."""
    from pushlab.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def walked(tmp_path_factory) -> dict:
    path = tmp_path_factory.mktemp("walk") / "out" / "episode.rrd"
    path.parent.mkdir()
    code, out, err = _pushlab("walk", *WALK_ARGS, "--record", str(path), "--json")
    assert code == 0, err[-3000:]
    return {"path": path, "summary": json.loads(out), "stderr": err}


@pytest.fixture(scope="module")
def served(tmp_path_factory) -> Path:
    """The recorder service's file of the same episode (sim, controller, recorder over Zenoh)."""
    import zenoh

    from pushlab.sim.local import LocalStack, Service, start_request, wait_for_tokens
    from pushlab.transport import keys
    from pushlab.transport.codec import dumps
    from pushlab.transport.zenoh_config import build_config

    root = tmp_path_factory.mktemp("served")
    with LocalStack([R], log_dir=str(root)) as stack:
        rec = Service("recorder", ["recorder", "--out", str(root / "recordings"), "--linger", "1",
                                   "--connect", stack.endpoint], log_dir=str(root))
        try:
            zid = rec.wait_ready()["zid"]
            with zenoh.open(build_config(stack.client_options())) as s:
                wait_for_tokens(s, [keys.sim_live_key(R), keys.live_key(keys.ROLE_RECORDER, zid)],
                                [keys.controller_live_selector()])
                [reply] = s.get(keys.control_key(R, "start"), payload=dumps(start_request(CFG)),
                                encoding=zenoh.Encoding.APPLICATION_JSON, timeout=30.0)
                assert reply.ok is not None, reply.err.payload.to_string()
            announced = rec.wait_ready(timeout=120.0)  # its next stdout line: the closed recording
        finally:
            rec.stop()
    assert announced["event"] == "recording" and announced["complete"], announced
    return Path(announced["path"])


def test_walk_record_writes_one_verified_file_atomically(walked):
    path = walked["path"]
    assert path.is_file() and path.stat().st_size > 0
    assert sorted(p.name for p in path.parent.iterdir()) == ["episode.rrd"]  # no part file left
    assert f"recorded {path}" in walked["stderr"] and f"pushlab view {path}" in walked["stderr"]
    rerun = Path(sys.executable).with_name("rerun")
    v = subprocess.run([str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert v.returncode == 0, v.stderr


def test_walk_record_is_the_same_episode(walked):
    from pushlab.episode.runner import run_episode

    assert run_episode(CFG).summary()["trajectory_sha256"] == walked["summary"]["trajectory_sha256"]
    rows = entity_rows(walked["path"])
    assert rows[L.push_arrow(R)] == 1 and rows[L.SUMMARY] == 1
    assert {L.SIM_TIME, L.STEP} <= timelines(walked["path"])
    texts = [t[0] for t in column(walked["path"], L.STATUS_LOG, "TextLog:text")]
    assert texts == ["sim running / ok", "sim finished / ok"]


def test_walk_record_holds_the_recorder_services_entities(walked, served):
    mine, theirs = walked["path"], served
    for static in (False, True):
        assert set(entity_rows(mine, static)) == set(entity_rows(theirs, static)), f"static={static}"
    assert timelines(mine) == timelines(theirs)
    # the same episode, tick for tick (lockstep): the per-tick streams have the same rows
    rows_mine, rows_theirs = entity_rows(mine), entity_rows(theirs)
    for entity in (L.joint("left_knee"), L.zmp(R, L.MEASURED), L.com(R)):
        assert rows_mine[entity] == rows_theirs[entity], entity


def test_walk_record_refuses_what_it_cannot_do(tmp_path):
    code, _, err = _pushlab("walk", "--steps", "1", "--record", str(tmp_path / "x.txt"))
    assert code == 2 and ".rrd" in err
    code, _, err = _pushlab("walk", "--steps", "1", "--via-zenoh", "--record", str(tmp_path / "x.rrd"))
    assert code == 2 and "in-process only" in err
    assert list(tmp_path.iterdir()) == []


def test_a_failed_recording_leaves_no_file(tmp_path):
    from pushlab.recorder.offline import record_events
    from pushlab.recorder.replay import episode_events

    def broken():
        for i, event in enumerate(episode_events(EpisodeConfig(steps=1), R, "ep1")):
            if i == 200:
                raise RuntimeError("the episode broke")
            yield event

    with pytest.raises(RuntimeError, match="broke"):
        record_events(broken(), tmp_path / "x.rrd")
    assert list(tmp_path.iterdir()) == []
