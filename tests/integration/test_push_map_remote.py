"""`pushlab map --controller-connect`: a tiny map measured against controller services that run on
their own (real processes on loopback: a router each, `pushlab serve controller --all` started
apart from the map, the map's own sim workers), next to the built-in in-process map.

Two controllers on two routers, mapped at the same time: the full strategy set, and the same
service told `--strategies none` (a deliberately weaker controller). The grid: 2 directions (0 and
180 deg) at one phase (2.0 s, right stance), 6-step walks passing 2 footsteps after the push,
a 0.1 m/s search, no edge pushes. Lockstep episodes over Zenoh are bit-identical to in-process
and the sim applies the same early stop, so each remote map equals the in-process map of its
strategy set cell for cell. The weaker controller is far weaker pushed from the front (180 deg:
0.41 against 0.79 m/s, measured 2026-12-18). Pushed from behind it passes a larger push than the
full set (0.48 against 0.40 m/s), an artefact of the short criterion: at 16.1 N s the bare gait
walks the 2 footsteps asked for and falls 0.4 s later, while the full set's capture step falls
at once.

Wall time (2026-12-18, the 2 shared cores at load 2-7 from other work): 58-80 s over four runs
of this module, about 100 CPU-s, the two remote maps (6 trials each) and the in-process map
running at the same time; the remote trials' CPU (sim and controller) is most of it.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import time

import pytest
import zenoh
from zenoh_client import Stack, client_config, endpoint, wait_token

from pushlab import cli
from pushlab.vocabulary import StrategySet

pytestmark = pytest.mark.timeout(900)  # three maps at once: 1-2 min on 2 idle cores

TINY = ["--gait", "normal", "--directions", "2", "--phases", "1", "--steps", "6", "--steps-after", "2",
        "--tolerance", "0.1", "--edge-factors", "1"]
#: Sim workers per remote map: two threads and sims for the full one, one for the weaker one.
WORKERS = {"full": 2, "weak": 1}
#: What must be the same in a remote cell and the in-process one.
CELL_KEYS = ("direction_deg", "phase_s", "support", "relative_direction", "max_impulse_ns", "max_dv_mps",
             "success", "analytic")


def map_in_process(out, *args: str) -> tuple[int, dict | None, str]:
    """``pushlab map --json`` run by ``cli.main`` here: (exit code, the printed map, stderr)."""
    printed, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(errors):
        code = cli.main(["map", *TINY, *args, "--out", str(out), "--json"])
    return code, (json.loads(printed.getvalue()) if code == 0 else None), errors.getvalue()


def map_process(out, stack: Stack, workers: int) -> subprocess.Popen:
    """``pushlab map --json --controller-connect`` as its own process."""
    argv = [sys.executable, "-m", "pushlab.cli", "map", *TINY, "--workers", str(workers), "--out", str(out),
            "--json", "--controller-connect", endpoint(stack.port)]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def printed_map(proc: subprocess.Popen, timeout: float = 240.0) -> dict:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out)


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """The two remote maps and the two in-process ones, with the wall time of it all."""
    with pytest.MonkeyPatch.context() as mp:
        # every process here shares 2 cores: the services wait for their answers without spinning
        mp.setenv("PUSHLAB_SPIN_S", "0")
        return _maps(tmp_path_factory)


def _maps(tmp_path_factory) -> dict:
    t0 = time.monotonic()
    weak, full = Stack(str(tmp_path_factory.mktemp("weak"))), Stack(str(tmp_path_factory.mktemp("full")))
    try:
        weak.router()
        full.router()
        controllers = {"weak": weak.controller("controller", "--all", "--strategies", StrategySet.NONE.value),
                       "full": full.controller("controller", "--all")}
        stacks = {"weak": weak, "full": full}
        for name, stack in stacks.items():
            controllers[name].ready()
            with zenoh.open(client_config(stack.port)) as session:
                wait_token(session, "pushlab/@live/controller/*/_all")
        procs = {name: map_process(tmp_path_factory.mktemp(name), stack, WORKERS[name])
                 for name, stack in stacks.items()}
        # meanwhile, the built-in controller in-process (one process: the remote maps use the cores)
        code, local, err = map_in_process(tmp_path_factory.mktemp("local"), "--workers", "1")
        assert code == 0, err
        remote = {name: printed_map(p) for name, p in procs.items()}
        # the weaker controller gone, nothing serves robots at its router: the map says so, measures nothing
        assert controllers["weak"].stop() == 0
        code, _, err = map_in_process(tmp_path_factory.mktemp("none"), "--controller-connect", endpoint(weak.port))
        no_controller = (code, err)
    finally:
        codes = {f"{name}-{k}": v for name, stack in (("weak", weak), ("full", full)) for k, v in stack.close().items()}
    assert set(codes.values()) == {0}, codes  # SIGTERM: every service exits cleanly
    wall = time.monotonic() - t0
    print(f"remote map test: {wall:.1f} s wall; remote trials {remote['full']['trials']} (full), "
          f"{remote['weak']['trials']} (weak)")
    return {"remote": remote, "local": local, "no_controller": no_controller,
            "endpoints": {"weak": endpoint(weak.port), "full": endpoint(full.port)}, "wall_s": wall}


def test_the_weaker_controller_recovers_less_from_the_front(maps):
    weak, full = ({c["direction_deg"]: c for c in maps["remote"][k]["cells"]} for k in ("weak", "full"))
    assert sorted(weak) == sorted(full) == [0.0, 180.0]
    assert weak[180.0]["max_dv_mps"] < 0.75 * full[180.0]["max_dv_mps"]
    assert weak[180.0]["max_impulse_ns"] < full[180.0]["max_impulse_ns"]


def test_the_full_remote_controller_gives_the_built_in_in_process_map(maps):
    remote, local = maps["remote"]["full"], maps["local"]
    assert [[c[k] for k in CELL_KEYS] for c in remote["cells"]] == [[c[k] for k in CELL_KEYS] for c in local["cells"]]
    assert remote["min_by_direction"] == local["min_by_direction"]


def test_map_json_names_the_controller_it_measured(maps):
    assert maps["local"]["controller"] == "built-in"
    for name in ("full", "weak"):
        remote = maps["remote"][name]
        assert remote["controller"] == maps["endpoints"][name]
        assert remote["ran_on"] == f"{WORKERS[name]} sim workers on {maps['endpoints'][name]}"
        assert remote["trials"]["trials"] >= 4 and remote["trials"]["trial_wall_s_mean"] > 0.0
    # the map.json strategy set is what the episodes asked for; the weak service overrode it
    assert maps["remote"]["weak"]["strategies"] == StrategySet.ANKLE_HIP_STEP.value


def test_no_controller_at_the_endpoint_is_a_clear_error(maps):
    code, err = maps["no_controller"]
    assert code == 2
    assert "no controller token serving every robot is alive at tcp/127.0.0.1:" in err
