"""The models a running service holds: everything in the store, the newest per task by default."""

from __future__ import annotations

import threading

from pushlab.analysis.model import Model
from pushlab.analysis.model_store import ModelStore, latest_by_task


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

    def reload(self) -> int:
        """Load every model of the store (already loaded ones are kept); returns the count."""
        with self._lock:
            by_id = dict(self._by_id)
            for mid in self.store.ids():
                if mid not in by_id:
                    try:
                        by_id[mid] = self.store.load(mid)
                    except (KeyError, ValueError, OSError):
                        continue
            self._by_id = by_id
            self._default = latest_by_task(list(by_id.values()))
            return len(by_id)

    def get(self, task: str, model_id: str | None = None) -> Model:
        if model_id is not None:
            m = self._by_id.get(model_id)
            if m is None:
                raise ModelNotFound(model_id)
            return m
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
