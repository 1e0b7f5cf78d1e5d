"""The demo run: model, processes, scenario over Zenoh, classifier answers, table, recordings."""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pushlab.config import PUSH_LEVEL_NAMES
from pushlab.demo import classifier as clf
from pushlab.demo.collect import EpisodeCollector
from pushlab.demo.scenario import ROBOT, STEPS, DemoEpisode, scenario
from pushlab.demo.stack import DemoStack
from pushlab.episode.log import NO_STRATEGY
from pushlab.transport import keys
from pushlab.vocabulary import RECOVERY_STRATEGIES, Clock

START_TIMEOUT_S = 15.0


@dataclass
class DemoOptions:
    out: Path = Path("recordings")
    models: Path = Path("models")
    dataset: Path = Path(".cache/pushlab/demo-push-dataset")
    logs: Path = Path(".cache/pushlab/demo-logs")
    levels: tuple[str, ...] = PUSH_LEVEL_NAMES
    steps: int = STEPS
    crouch: bool = True
    classifier: bool = True
    recorder: bool = True
    train: bool = True  # train a push model when the store has none
    train_trials: int = 32
    workers: int = 2
    episode_timeout_s: float = 120.0
    bodies_hz: float | None = None  # the sim's default


@dataclass
class DemoEpisodeResult:
    """One demo episode as the table shows it: the sim's summary, what was done and what the classifier said."""

    name: str
    gait: str
    level: str
    episode: str
    ticks: int
    wall_s: float
    summary: dict
    impulse_ns: float | None = None
    delta_v_mps: float | None = None
    strategy: str = NO_STRATEGY
    recovered: bool | None = None
    region: str = "-"
    predicted: str | None = None
    prediction_note: str = ""
    recording: str | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k not in ("summary", "extra")}
        d["fell"] = bool(self.summary.get("fell"))
        d["sim_time_s"] = self.summary.get("sim_time_s")
        return d


class Progress:
    """Timestamped progress lines (to stderr when the result goes to stdout as JSON)."""

    def __init__(self, stream) -> None:
        self.t0 = time.monotonic()
        self.stream = stream

    def __call__(self, msg: str) -> None:
        print(f"[{time.monotonic() - self.t0:6.1f}s] {msg}", file=self.stream, flush=True)


def _control(session, verb: str, body: dict) -> dict:
    import zenoh

    replies = list(session.get(keys.control_key(ROBOT, verb), payload=json.dumps(body),
                               encoding=zenoh.Encoding.APPLICATION_JSON, timeout=START_TIMEOUT_S))
    if not replies:
        raise RuntimeError(f"the sim did not answer control/{verb}")
    r = replies[0]
    if r.ok is None:
        raise RuntimeError(f"control/{verb} refused: {r.err.payload.to_string()}")
    return json.loads(r.ok.payload.to_bytes())


def play_episode(session, inbox, stack: DemoStack, ep: DemoEpisode,
             timeout_s: float) -> tuple[EpisodeCollector, dict, float]:
    """Start ``ep`` on the sim and collect its streams until its summary arrives."""
    t0 = time.perf_counter()
    episode = _control(session, "start", ep.start_request())["episode"]
    col = EpisodeCollector(episode)
    feed = {keys.STATE: col.add_state, keys.TRUTH: col.add_truth, keys.ZMP: col.add_zmp,
            keys.COMMAND: col.add_command}
    deadline = time.monotonic() + timeout_s
    while True:
        ev = inbox.get(0.5)
        if ev is None:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{ep.name}: no episode summary after {timeout_s:.0f} s")
            dead = [n for n in stack.dead() if n in ("sim", "controller", "router")]
            if dead:
                raise RuntimeError(f"{dead[0]} exited:\n{stack.services[dead[0]].log_tail()}")
            continue
        kind, sample = ev
        if kind == keys.EPISODE:
            summary = json.loads(sample.payload.to_bytes())
            if summary.get("episode_id") == episode:
                return col, summary, time.perf_counter() - t0
        else:
            feed[kind](sample.payload)


def _outcome(res: DemoEpisodeResult, col: EpisodeCollector) -> dict:
    """Fill impulse, dv, strategy, recovered and region from the summary and the per-tick log."""
    from pushlab.analysis.dataset.labels import region_label

    log = col.log()
    s = res.summary
    fell = bool(s.get("fell"))
    push = (s.get("pushes") or [{}])[0]
    t_push = push.get("time_s")
    res.impulse_ns = push.get("impulse_ns")
    res.delta_v_mps = push.get("delta_v_mps")
    strategy = push.get("strategy")
    if strategy is None:  # older cores: the strongest recovery strategy used after the push
        after = log["strategy"][log["t"] >= (t_push or 0.0)]
        used = Counter(str(x) for x in after)
        strategy = next((r for r in reversed(RECOVERY_STRATEGIES) if used.get(r)), NO_STRATEGY)
    res.strategy = str(strategy)
    res.recovered = bool(push["recovered"]) if "recovered" in push else not fell
    res.region = region_label(log["t"], log["region"], t_push, fell) if len(log["t"]) else "-"
    return log


def _prepare_classifier(opts: DemoOptions, progress, notes: dict[str, str]) -> bool:
    """Train a push model if needed and allowed; True when the classifier can answer."""
    if not opts.classifier:
        notes["classifier"] = "off (--no-classifier)"
        return False
    if opts.train and not clf.model_ids(opts.models):
        progress(f"no push model in {opts.models}/: generating {opts.train_trials} episodes into "
                 f"{opts.dataset}/ (cached) and training K-means")
    outcome = clf.ensure_model(opts.models, opts.dataset, opts.train_trials, opts.workers) if opts.train else (
        clf.Outcome(bool(clf.model_ids(opts.models)), f"no push model in {opts.models}/ (training off)"))
    progress(f"classifier: {outcome.message}" if outcome.ok else f"classifier unavailable: {outcome.message}")
    notes["classifier"] = outcome.message
    return outcome.ok


def _play_and_classify(session, inbox, pub, stack: DemoStack, ep: DemoEpisode, opts: DemoOptions,
                       use_classifier: bool, progress) -> DemoEpisodeResult:
    """One episode: played over Zenoh, its outcome filled in, and (optionally) the classifier's level."""
    from pushlab.recorder.predictions import encode_prediction

    col, summary, wall = play_episode(session, inbox, stack, ep, opts.episode_timeout_s)
    res = DemoEpisodeResult(ep.name, ep.gait, ep.level, col.episode or "", len(col.ticks()), wall, summary)
    _outcome(res, col)
    if use_classifier:
        pred, why = clf.ask(session, col.row(ep.gait, summary.get("speed_mps", 0.0)))
        if pred is not None:
            res.predicted = str(pred.get("label"))
            pub.put(encode_prediction(ROBOT, res.episode, clf.TASK, res.predicted, pred.get("model_id"),
                                      truth=ep.level, t=summary.get("sim_time_s")))
        else:
            res.prediction_note = why
            progress(f"classifier did not answer for {ep.name}: {why}")
    return res


def _run_episodes(stack: DemoStack, episodes: list[DemoEpisode], opts: DemoOptions, use_classifier: bool,
                  progress) -> list[DemoEpisodeResult]:
    """Every episode of the scenario through the running stack, from a client session of its own."""
    import zenoh

    from pushlab.recorder.predictions import prediction_key
    from pushlab.sim.local import wait_for_tokens
    from pushlab.transport.zenoh_config import ZenohOptions, build_config, free_port, loopback_endpoint
    from pushlab.transport.zenoh_loop import Inbox

    results: list[DemoEpisodeResult] = []
    zopts = ZenohOptions(mode="peer", listen=[loopback_endpoint(free_port())], connect=[stack.endpoint])
    with zenoh.open(build_config(zopts)) as session:
        inbox = Inbox()
        subs = [session.declare_subscriber(keys.robot_key(ROBOT, s), inbox.handler(s))
                for s in (keys.STATE, keys.TRUTH, keys.ZMP, keys.COMMAND, keys.EPISODE)]
        pub = session.declare_publisher(prediction_key(ROBOT), encoding=zenoh.Encoding.APPLICATION_JSON)
        wait_for_tokens(session, [keys.sim_live_key(ROBOT)], [keys.controller_live_selector()])
        progress(f"services up; running {len(episodes)} episodes ({Clock.LOCKSTEP})")
        for i, ep in enumerate(episodes, 1):
            res = _play_and_classify(session, inbox, pub, stack, ep, opts, use_classifier, progress)
            results.append(res)
            progress(f"episode {i}/{len(episodes)} {ep.name}: {res.ticks} ticks in {res.wall_s:.1f} s, "
                     f"strategy {res.strategy}, {'recovered' if res.recovered else 'fell'}"
                     + (f", classifier says {res.predicted}" if res.predicted else ""))
        for s in subs:
            s.undeclare()
        pub.undeclare()
    return results


def run_demo(opts: DemoOptions, progress) -> dict[str, Any]:
    """The whole demo: model, processes, every episode, recordings; every process is stopped at the end."""
    t_start = time.monotonic()
    episodes = scenario(tuple(opts.levels), opts.steps, opts.crouch)
    notes: dict[str, str] = {}
    use_classifier = _prepare_classifier(opts, progress, notes)
    results: list[DemoEpisodeResult] = []
    stack = DemoStack(ROBOT, opts.logs, opts.out if opts.recorder else None,
                      opts.models if use_classifier else None, progress, opts.bodies_hz)
    codes: dict[str, int | None] = {}
    try:
        stack.start()
        notes.update(stack.missing)
        use_classifier = use_classifier and stack.has("classifier")
        results = _run_episodes(stack, episodes, opts, use_classifier, progress)
        for name in stack.dead():
            if name in ("recorder", "classifier"):
                notes[name] = f"exited during the run (log: {stack.services[name].log_path})"
                progress(f"{name} {notes[name]}")
    finally:
        progress("stopping services")
        codes = stack.stop()
    recordings = _recordings(opts.out, results) if opts.recorder and "recorder" not in notes else []
    return {"episodes": [r.to_dict() for r in results], "recordings": recordings, "notes": notes,
            "exit_codes": codes, "wall_s": round(time.monotonic() - t_start, 2)}


def _recordings(out: Path, results: list[DemoEpisodeResult]) -> list[str]:
    paths = []
    for r in results:
        found = sorted(out.glob(f"*-{r.episode}.rrd"))
        r.recording = str(found[-1]) if found else None
        if found:
            paths.append(str(found[-1]))
    return paths
