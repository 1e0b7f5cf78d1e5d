"""The recorder service: subscribes to ``pushlab/**`` and writes one Rerun ``.rrd`` per episode."""
