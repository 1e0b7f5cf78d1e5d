"""Episodes: configuration (with the one push validator), the per-tick log and the in-process runner."""
