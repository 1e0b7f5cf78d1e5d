"""The models a running service holds: every valid model of the store, the invalid ones with
their reasons, and each task's default: the model the store's promotion file names (never the
newest by ``created``: a planted model must not become the default by its date)."""

from __future__ import annotations

import logging
import threading

from pushlab.analysis.model import Model
from pushlab.analysis.model_store import InvalidModel, ModelStore

log = logging.getLogger("pushlab.classifier")


class ModelNotFound(KeyError):
    pass


class NoModel(LookupError):
    """No model for the task yet (the service answers 503)."""


class ModelRegistry:
    def __init__(self, store: ModelStore):
        self.store = store
        self._lock = threading.Lock()
        self._by_id: dict[str, Model] = {}
        self._default: dict[str, Model] = {}
        self.invalid: dict[str, str] = {}  # model id (or the promotion file) -> why it is not served

    def reload(self) -> int:
        """Load every model of the store (already loaded ones are kept; invalid ones are logged,
        listed and retried next time) and the promotions; returns the count of valid models."""
        with self._lock:
            by_id, invalid = {}, {}
            for mid in self.store.ids():
                if mid in self._by_id:
                    by_id[mid] = self._by_id[mid]
                    continue
                try:
                    by_id[mid] = self.store.load(mid)
                except KeyError:
                    continue
                except InvalidModel as exc:
                    invalid[mid] = str(exc)
                    if self.invalid.get(mid) != str(exc):
                        log.warning("model %s skipped: %s", mid, exc)
            self._by_id, self.invalid = by_id, invalid
            self._default = self._promoted(by_id)
            return len(by_id)

    def _promoted(self, by_id: dict[str, Model]) -> dict[str, Model]:
        try:
            named = self.store.promoted()
        except InvalidModel as exc:
            self.invalid["promoted"] = str(exc)
            log.warning("no default models: %s", exc)
            return {}
        out = {}
        for task, mid in named.items():
            m = by_id.get(mid)
            if m is None or m.task != task:
                log.warning("promoted %s model %s is not a valid %s model of the store", task, mid, task)
                continue
            out[task] = m
        return out

    def promote(self, model_id: str) -> Model:
        """Make a valid model its task's default (written to the store's promotion file)."""
        m = self.by_id(model_id)
        with self._lock:
            self.store.promote(m)
            self._default = dict(self._default) | {m.task: m}
        return m

    def get(self, task: str, model_id: str | None = None) -> Model:
        if model_id is not None:
            return self.by_id(model_id)
        m = self._default.get(task)
        if m is None:
            raise NoModel(task)
        return m

    def by_id(self, model_id: str) -> Model:
        m = self._by_id.get(model_id)
        if m is None:
            raise ModelNotFound(model_id)
        return m

    def models(self) -> list[Model]:
        return sorted(self._by_id.values(), key=lambda m: (m.created, m.id))

    def defaults(self) -> dict[str, str]:
        return {t: m.id for t, m in self._default.items()}

    @property
    def ready(self) -> bool:
        return bool(self._default)


def after_training(registry: ModelRegistry, job: dict) -> int:
    """Load the model a job trained (and promote it when the job asked to); the model count."""
    n = registry.reload()
    if job.get("promote") and job.get("model_id"):
        try:
            registry.promote(job["model_id"])
        except ModelNotFound:
            log.warning("job %s: model %s is not valid, not promoted", job.get("job_id"), job["model_id"])
    return n
