"""`make bench`: run every benchmark under tests/bench in turn; each prints one JSON object."""

from __future__ import annotations

import importlib
import sys

BENCHES = ("bench_walking", "bench_sweep", "bench_zenoh", "bench_realtime", "bench_classifier", "bench_recorder")


def main() -> int:
    failed = 0
    for name in BENCHES:
        print(f"# {name}", flush=True)
        try:
            importlib.import_module(f"tests.bench.{name}").main()
        except Exception as exc:  # report and go on with the other benchmarks
            failed += 1
            print(f"# {name} failed: {exc!r}", file=sys.stderr, flush=True)
        sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
