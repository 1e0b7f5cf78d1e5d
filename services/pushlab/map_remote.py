"""`pushlab map --controller-connect ENDPOINT`: a push map measured against a controller service
that runs elsewhere (any process speaking docs/zenoh.md's command protocol, lease and seals included).

The map process connects to the Zenoh router (or peer) at ENDPOINT as a client, checks that a
controller serving every robot is alive there (its token ``pushlab/@live/controller/<instance>/_all``)
and starts one sim worker subprocess per worker thread (``pushlab serve sim --robot map-<tag>-<i>
--connect ENDPOINT``). Each thread owns one sim and runs its cells' bisections
(``push_map.measure_cell`` with this module's trial); each trial is one lockstep episode started
through ``control/start`` and read back from its summary on ``episode``.

How a remote trial compares with the in-process one (``boundary.trial``): the pass criterion is
the same, computed by the same code (``pushlab.episode.runner.StopWatch``): not fallen, and the
controller walking again (strategy ``walk``) ``steps_after`` whole footsteps after the push ended;
the start request carries it as ``stop_steps`` and the sim ends the episode there
(``end_reason: "stopped early"``), or the episode runs to a fall or to the end of its plan (then
recovered = not fallen and every planned footstep walked). The in-process trial forks the walk
just before the push (``WalkFork``); the remote one walks from t = 0 every time (the same
trajectory: the fork is bit-identical to a fresh episode and lockstep over Zenoh to in-process),
so with the built-in controller served remotely a map gives the in-process map's cells exactly,
each trial costing the walk up to the push again and a round trip per control tick. The
footsteps and the strategy are the controller's own report (``steps_completed``, ``strategy``,
``done`` of its commands); the fall is the plant's. The cells' phases and first brackets come
from the built-in controller's unpushed walk, as in-process.
"""

from __future__ import annotations

import queue
import threading
import time
import uuid
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor, as_completed

from pushlab.analysis.boundary import Probe, probe_config
from pushlab.analysis.push_map import CellTask, measure_cell
from pushlab.config import every_core
from pushlab.sim.local import EpisodeClient, Service, start_request
from pushlab.transport import keys
from pushlab.transport.messages import EndReason
from pushlab.transport.zenoh_config import ZenohOptions, build_config

#: A trial's episode ends for one of these; any other end (no controller, interrupted) voids the map.
TRIAL_ENDS = (EndReason.DONE, EndReason.FELL, EndReason.STOPPED_EARLY)
TRIAL_TIMEOUT_S = 300.0
#: A map sim degrades after this long without a command (a slow controller is waited for: a map has
#: no deadline) and ends the episode this long after that (the trial is then void).
LOCKSTEP_TIMEOUT_S = 10.0
GIVE_UP_S = 5.0
#: While a trial waits, the controller's token is looked for this often; missing this long fails it.
TOKEN_CHECK_S = 2.0
TOKEN_MISSING_S = 6.0


class RemoteMapError(ConnectionError):
    """The remote controller cannot be measured (nothing at the endpoint, no controller, a void trial)."""


def serving_controllers(session, robot: str | None = None, timeout_s: float = 1.0) -> dict[str, str | None]:
    """The live controller tokens: instance -> the robot it serves (None: every robot); with
    ``robot``, only those serving it."""
    out: dict[str, str | None] = {}
    for rep in session.liveliness().get(keys.controller_live_selector(), timeout=timeout_s):
        if rep.ok is None:
            continue
        try:
            instance, served = keys.parse_controller_live_key(str(rep.ok.key_expr))
        except ValueError:
            continue
        serves = robot is None or served is None or served == robot
        if serves and out.get(instance, "") is not None:  # an /_all token wins over the instance's others
            out[instance] = served
    return out


def trial_request(probe: Probe, impulse: float) -> dict:
    """The ``control/start`` request of one trial: the probe's episode, its early stop."""
    req = start_request(probe_config(probe, impulse))
    if probe.stop_steps is not None:
        req["stop_steps"] = probe.stop_steps
    return req


class SimWorker:
    """One sim worker subprocess on the endpoint and the trials it runs, one at a time."""

    def __init__(self, session, endpoint: str, robot: str, sensors: str, log_dir: str | None = None):
        self.session, self.robot = session, keys.check_robot_id(robot)
        argv = ["sim", "--robot", self.robot, "--connect", endpoint, "--sensors", str(sensors),
                "--lockstep-timeout", f"{LOCKSTEP_TIMEOUT_S:g}", "--give-up", f"{GIVE_UP_S:g}", "--bodies-hz", "0"]
        self.service = Service(f"map-sim-{self.robot}", argv, log_dir=log_dir)
        self.client: EpisodeClient | None = None
        self.closing = threading.Event()
        self._token_seen = self._token_checked = 0.0
        self.trials = 0
        self.trial_wall_s = 0.0

    def ready(self, timeout_s: float = 60.0) -> None:
        try:
            self.service.wait_ready(timeout_s)
        except RuntimeError as exc:
            raise RemoteMapError(str(exc)) from None
        self.client = EpisodeClient(self.session, self.robot)

    def failed(self) -> str | None:
        """Why the trial under way cannot end (asked every second while it waits)."""
        if self.closing.is_set():
            return "the map is shutting down"
        if self.service.proc.poll() is not None:
            return f"sim worker {self.robot} exited:\n{self.service.log_tail()}"
        now = time.monotonic()
        if now - self._token_checked >= TOKEN_CHECK_S:
            self._token_checked = now
            if serving_controllers(self.session, self.robot):
                self._token_seen = now
            elif now - self._token_seen > TOKEN_MISSING_S:
                return f"no controller token serving {self.robot} for {TOKEN_MISSING_S:g} s"
        return None

    def trial(self, probe: Probe, impulse: float) -> tuple[bool, float]:
        """(recovered, measured COM velocity change): one lockstep episode through the remote controller."""
        assert self.client is not None, "ready() first"
        t0 = time.perf_counter()
        self._token_seen = self._token_checked = time.monotonic()
        try:
            summary = self.client.run(trial_request(probe, impulse), TRIAL_TIMEOUT_S, self.failed)
        except (RuntimeError, TimeoutError) as exc:
            raise RemoteMapError(f"trial of {impulse:.3f} N s at {probe.time_s} s, {probe.angle_deg:g} deg: "
                                 f"{exc}") from None
        end = summary.get("end_reason")
        if end not in TRIAL_ENDS or summary.get("handovers"):
            raise RemoteMapError(f"trial of {impulse:.3f} N s at {probe.time_s} s, {probe.angle_deg:g} deg is void: "
                                 f"the episode ended {end!r} after {summary.get('handovers')} hand-overs "
                                 f"(the controller stopped answering)")
        self.trials += 1
        self.trial_wall_s += time.perf_counter() - t0
        push = summary["pushes"][0]
        return bool(push["recovered"]), float(push["delta_v_mps"])

    def close(self) -> None:
        self.closing.set()
        if self.client is not None:
            self.client.close()
        self.service.stop()


class RemoteCells:
    """A ``push_map_run.CellRunner``: the cells against the controller at ``endpoint``, from
    ``workers`` threads in this process, each owning one sim worker subprocess."""

    def __init__(self, endpoint: str, sensors: str, workers: int | None = None, log_dir: str | None = None):
        self.endpoint = endpoint
        self.sensors = sensors
        self.workers = workers or every_core()
        self.log_dir = log_dir
        self.controller = endpoint
        self.ran_on = f"{self.workers} sim workers on {endpoint}"
        self.tag = uuid.uuid4().hex[:8]
        self.session = None
        self.sims: list[SimWorker] = []

    def __enter__(self) -> RemoteCells:
        import zenoh

        try:
            self.session = zenoh.open(build_config(ZenohOptions(mode="client", connect=[self.endpoint])))
        except zenoh.ZError as exc:
            raise RemoteMapError(f"nothing answers at {self.endpoint} (no Zenoh router or peer): {exc}") from None
        try:
            self._check_controller()
        except BaseException:
            self.close()
            raise
        return self

    def _check_controller(self, wait_s: float = 3.0) -> None:
        """A controller serving every robot must be alive (the map's robots get fresh ids)."""
        deadline = time.monotonic() + wait_s
        while True:
            present = serving_controllers(self.session)
            if any(served is None for served in present.values()):
                return
            if time.monotonic() >= deadline:
                break
            time.sleep(0.2)
        only = sorted({r for r in present.values() if r is not None})
        hint = f"; the controllers there serve only {', '.join(only)} (start one with --all)" if only else ""
        raise RemoteMapError(f"no controller token serving every robot is alive at {self.endpoint} "
                             f"({keys.controller_live_selector()}: none ends in /{keys.ALL_ROBOTS}){hint}")

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for sim in self.sims:
            sim.close()
        self.sims.clear()
        if self.session is not None:
            self.session.close()
            self.session = None

    def start_sims(self, n: int) -> list[SimWorker]:
        """``n`` sim workers, started together; each ready and served by a controller."""
        assert self.session is not None, "use RemoteCells as a context manager"
        new = [SimWorker(self.session, self.endpoint, f"map-{self.tag}-{len(self.sims) + i}", self.sensors,
                         self.log_dir) for i in range(n)]
        self.sims.extend(new)
        for sim in new:
            sim.ready()
        return new

    def __call__(self, tasks: list[CellTask]) -> Iterator[dict]:
        free: queue.SimpleQueue[SimWorker] = queue.SimpleQueue()
        for sim in self.start_sims(max(1, min(self.workers, len(tasks)))):
            free.put(sim)

        def measure(task: CellTask) -> dict:
            sim = free.get()
            try:
                return measure_cell(task, sim.trial)
            finally:
                free.put(sim)

        pool = ThreadPoolExecutor(max_workers=len(self.sims), thread_name_prefix="map-cell")
        finished = False
        try:
            for fut in as_completed([pool.submit(measure, t) for t in tasks]):
                yield fut.result()
            finished = True
        finally:
            if not finished:
                for sim in self.sims:
                    sim.closing.set()  # the trials under way give up within a second
            pool.shutdown(wait=finished, cancel_futures=True)

    def trial_stats(self) -> dict:
        """Trials run and their mean wall time (s), over every sim worker."""
        n = sum(s.trials for s in self.sims)
        return {"trials": n, "trial_wall_s_mean": sum(s.trial_wall_s for s in self.sims) / n if n else None}


__all__ = ["RemoteCells", "RemoteMapError", "SimWorker", "serving_controllers", "trial_request"]
