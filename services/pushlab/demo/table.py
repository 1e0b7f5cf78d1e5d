"""The demo's results table (plain text, fixed-width columns)."""

from __future__ import annotations

from collections.abc import Sequence

COLUMNS: tuple[tuple[str, str], ...] = (
    ("episode", "name"), ("push level", "level"), ("impulse N s", "impulse_ns"), ("COM dv m/s", "delta_v_mps"),
    ("strategy", "strategy"), ("recovered", "recovered"), ("predicted level", "predicted"),
    ("ZMP region", "region"),
)


def _cell(key: str, v) -> str:
    if v is None:
        return "-"
    if key == "recovered":
        return "yes" if v else "no (fell)"
    if isinstance(v, float):
        return f"{v:+.3f}" if key == "delta_v_mps" else f"{v:.2f}"
    return str(v)


def render(rows: Sequence[dict]) -> str:
    head = [h for h, _ in COLUMNS]
    body = [[_cell(k, r.get(k)) for _, k in COLUMNS] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()  # noqa: E731
    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(head), sep, *(line(b) for b in body)])
