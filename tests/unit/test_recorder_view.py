"""``pushlab view``: which files, which command line, loopback only, and a viewer that stops with it."""

from __future__ import annotations

import contextlib
import io
import queue
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import pytest

pytest.importorskip("rerun")

from pushlab import view_cli  # noqa: E402
from pushlab.cli import main  # noqa: E402

LOOPBACK = "127.0.0.1"
GONE_S = 20.0  # how long a stopped viewer may take to release its ports


def _tiny(path: Path) -> Path:
    import rerun as rr

    rec = rr.RecordingStream("pushlab-test", recording_id=path.stem)
    rec.save(str(path))
    rec.log("x", rr.Points3D([[0.0, 0.0, 0.0]]))
    rec.flush()
    rec.disconnect()
    return path


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _listening(port: int) -> bool:
    try:
        with socket.create_connection((LOOPBACK, port), timeout=0.5):
            return True
    except OSError:
        return False


def _released(ports: list[int]) -> bool:
    deadline = time.monotonic() + GONE_S
    while any(_listening(p) for p in ports):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def test_a_folder_is_its_recordings_in_name_order(tmp_path):
    for name in ("b.rrd", "a.rrd", ".c.rrd.part", ".hidden.rrd", "notes.txt"):
        (tmp_path / name).write_bytes(b"")
    assert [p.name for p in view_cli.recordings(tmp_path)] == ["a.rrd", "b.rrd"]
    assert view_cli.recordings(tmp_path / "a.rrd") == [tmp_path / "a.rrd"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no .rrd"):
        view_cli.recordings(tmp_path / "empty")
    with pytest.raises(ValueError, match="no such recording"):
        view_cli.recordings(tmp_path / "missing.rrd")


def test_native_command_opens_every_recording(tmp_path):
    a, b = _tiny(tmp_path / "a.rrd"), _tiny(tmp_path / "b.rrd")
    code, out, _ = _run("view", str(tmp_path), "--dry-run")
    assert code == 0
    argv = shlex.split(out.strip())
    assert Path(argv[0]).name == "rerun" and argv[1:] == [str(a), str(b)]


def test_web_command_binds_loopback_and_names_its_url(tmp_path):
    a = _tiny(tmp_path / "a.rrd")
    code, out, _ = _run("view", str(a), "--web", "--port", "9123", "--grpc-port", "9124", "--dry-run")
    assert code == 0
    cmd, url = out.strip().splitlines()
    argv = shlex.split(cmd)
    assert argv[argv.index("--bind") + 1] == LOOPBACK
    assert argv[argv.index("--web-viewer-port") + 1] == "9123" and argv[argv.index("--port") + 1] == "9124"
    assert "--serve-web" in argv and argv[-1] == str(a)
    parts = urlsplit(url)
    assert (parts.hostname, parts.port) == (LOOPBACK, 9123)
    assert parse_qs(parts.query)["url"] == [f"rerun+http://{LOOPBACK}:9124/proxy"]


def test_a_busy_port_or_no_recording_is_refused(tmp_path):
    a = _tiny(tmp_path / "a.rrd")
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        s.listen()
        busy = s.getsockname()[1]
        code, _, err = _run("view", str(a), "--web", "--port", str(busy))
    assert code == 2 and f"{LOOPBACK}:{busy} is in use" in err
    code, _, err = _run("view", str(tmp_path / "none.rrd"))
    assert code == 2 and "no such recording" in err


def _serve(path: Path) -> tuple[subprocess.Popen, list[int]]:
    proc = subprocess.Popen([sys.executable, "-m", "pushlab.cli", "view", str(path), "--web", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    lines: queue.SimpleQueue = queue.SimpleQueue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    try:
        url = lines.get(timeout=60).rsplit(" ", 1)[-1].strip()
    except queue.Empty:
        proc.kill()
        raise
    parts = urlsplit(url)
    return proc, [parts.port, urlsplit(parse_qs(parts.query)["url"][0]).port]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_the_viewer_stops_with_pushlab_view(tmp_path, sig):
    """SIGTERM: ``pushlab view`` stops the viewer's process group; SIGKILL (nothing to clean up):
    the viewer binary is told by the kernel (parent-death signal) and exits too."""
    proc, ports = _serve(_tiny(tmp_path / "a.rrd"))
    try:
        assert all(_listening(p) for p in ports)
        proc.send_signal(sig)
        code = proc.wait(30)
        assert code == (0 if sig == signal.SIGTERM else -signal.SIGKILL)
        assert _released(ports), f"the viewer still serves on {ports}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_demos_hint_opens_its_recordings(tmp_path):
    from pushlab.demo.cli import recordings_hint

    out = tmp_path / "recordings"
    out.mkdir()
    files = [str(_tiny(out / f"{name}.rrd")) for name in ("ep1", "ep2")]
    hint = recordings_hint(files, out)
    commands = [line.strip().split(": ", 1)[-1].split("   ")[0] for line in hint.splitlines() if "pushlab view" in line]
    assert commands == [f"pushlab view {files[0]}", f"pushlab view {out}"]
    assert f"pushlab view {out} --web" in hint
    for cmd, expected in zip(commands, (files[:1], files), strict=True):
        code, printed, _ = _run(*shlex.split(cmd)[1:], "--dry-run")
        assert code == 0 and shlex.split(printed)[1:] == expected
