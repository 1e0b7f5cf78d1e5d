"""`pushlab view PATH [--web [--port P]]`: open recordings in the Rerun viewer.

PATH is an ``.rrd`` file or a folder of them (its ``*.rrd``, oldest name first). Without ``--web``
it runs the native viewer (``rerun FILE...``). With ``--web`` it runs ``rerun --serve-web`` bound
to 127.0.0.1 only (the web viewer's HTTP server on ``--port``, the gRPC server that feeds it the
recordings on ``--grpc-port``), waits until both accept connections, prints the viewer's URL and
serves until interrupted; then it stops the viewer's whole process group (the ``rerun`` console
script is a wrapper around the viewer binary, which would otherwise keep serving).
``--dry-run`` prints the command line instead of running it.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

LOOPBACK = "127.0.0.1"
DEFAULT_WEB_PORT = 9090  # rerun's own default
READY_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = sub.add_parser("view", help="open a recording (or a folder of them) in the Rerun viewer")
    p.add_argument("path", metavar="PATH", help="an .rrd file or a folder of .rrd files")
    p.add_argument("--web", action="store_true",
                   help=f"serve Rerun's web viewer on {LOOPBACK} (only) instead of opening the native one")
    p.add_argument("--port", type=int, default=DEFAULT_WEB_PORT, metavar="P",
                   help=f"web viewer HTTP port (default {DEFAULT_WEB_PORT}; 0 = a free one)")
    p.add_argument("--grpc-port", type=int, default=0, metavar="G",
                   help="port of the gRPC server that streams the recordings to the web viewer (default a free one)")
    p.add_argument("--dry-run", action="store_true", help="print the viewer's command line and exit")
    p.set_defaults(func=_view)


def rerun_executable(binary: bool = False) -> str:
    """The ``rerun`` beside this Python (the viewer of the installed rerun-sdk), else the one on PATH;
    with ``binary``, the viewer binary itself when the installed ``rerun_cli`` ships one (not its wrapper)."""
    if binary:
        try:
            import rerun_cli

            exe = Path(rerun_cli.__file__).with_name("rerun")
            if exe.is_file() and os.access(exe, os.X_OK):
                return str(exe)
        except ImportError:
            pass
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("no `rerun` viewer found (pip install rerun-sdk)")
    return found


def recordings(path: str | Path) -> list[Path]:
    """``path`` if it is a file, else the ``*.rrd`` files of the folder (sorted); ValueError if none."""
    p = Path(path)
    if p.is_dir():
        files = sorted(f for f in p.glob("*.rrd") if f.is_file() and not f.name.startswith("."))
        if not files:
            raise ValueError(f"no .rrd recordings in {str(p)!r}")
        return files
    if not p.is_file():
        raise ValueError(f"no such recording: {str(p)!r}")
    return [p]


def port_free(port: int) -> bool:
    """Whether nothing listens on ``127.0.0.1:port`` yet (so what answers there later is our viewer)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((LOOPBACK, port))
        except OSError:
            return False
    return True


def native_command(files: list[Path], rerun: str) -> list[str]:
    return [rerun, *map(str, files)]


def web_command(files: list[Path], rerun: str, web_port: int, grpc_port: int) -> list[str]:
    """``rerun --serve-web`` with both of its servers on loopback."""
    return [rerun, "--serve-web", "--bind", LOOPBACK, "--port", str(grpc_port), "--web-viewer-port", str(web_port),
            *map(str, files)]


def web_url(web_port: int, grpc_port: int) -> str:
    """The web viewer's page, told where its recordings come from."""
    return f"http://{LOOPBACK}:{web_port}/?url={quote(f'rerun+http://{LOOPBACK}:{grpc_port}/proxy', safe='')}"


def wait_listening(proc: subprocess.Popen, ports: list[int], timeout: float = READY_TIMEOUT_S) -> None:
    """Until every port accepts a connection on loopback; RuntimeError if ``proc`` exits first."""
    deadline = time.monotonic() + timeout
    waiting = list(ports)
    while waiting:
        if proc.poll() is not None:
            raise RuntimeError(f"the viewer exited ({proc.returncode}) before it served")
        try:
            with socket.create_connection((LOOPBACK, waiting[0]), timeout=0.5):
                waiting.pop(0)
                continue
        except OSError:
            pass
        if time.monotonic() >= deadline:
            raise TimeoutError(f"the viewer did not listen on {LOOPBACK}:{waiting[0]} within {timeout:.0f} s")
        time.sleep(0.1)


def stop_group(proc: subprocess.Popen, timeout: float = STOP_TIMEOUT_S) -> None:
    """SIGTERM the viewer's whole process group, SIGKILL what is left of it after ``timeout``."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and (proc.poll() is None or _group_alive(proc.pid)):
            time.sleep(0.05)
        if not _group_alive(proc.pid):
            break
    proc.wait()


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def _die_with_parent() -> None:
    """In the child before exec (Linux): SIGTERM when the process that started it dies, even by SIGKILL."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _raise_interrupt(signum, frame) -> None:  # noqa: ARG001
    raise KeyboardInterrupt


def serve_web(argv: list[str], web_port: int, grpc_port: int) -> int:
    """Run ``argv`` (a ``web_command``) in its own process group, print the URL, serve until stopped."""
    proc = subprocess.Popen(argv, start_new_session=True, stdin=subprocess.DEVNULL,
                            preexec_fn=_die_with_parent if sys.platform == "linux" else None)
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        wait_listening(proc, [grpc_port, web_port])
        print(f"Rerun web viewer (loopback only): {web_url(web_port, grpc_port)}", flush=True)
        print("serving; Ctrl-C stops it", file=sys.stderr, flush=True)
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        stop_group(proc)


def _view(args: argparse.Namespace) -> int:
    try:
        files = recordings(args.path)
        rerun = rerun_executable(binary=args.web)
    except (ValueError, FileNotFoundError) as exc:
        print(f"pushlab view: {exc}", file=sys.stderr)
        return 2
    if not args.web:
        argv = native_command(files, rerun)
        if args.dry_run:
            print(shlex.join(argv))
            return 0
        return subprocess.call(argv)
    from pushlab.transport.zenoh_config import free_port

    web_port = args.port or free_port()
    grpc_port = args.grpc_port or free_port()
    while grpc_port == web_port and not args.grpc_port:
        grpc_port = free_port()
    if web_port == grpc_port:
        print("pushlab view: --port and --grpc-port must differ", file=sys.stderr)
        return 2
    argv = web_command(files, rerun, web_port, grpc_port)
    if args.dry_run:
        print(shlex.join(argv))
        print(web_url(web_port, grpc_port))
        return 0
    busy = [p for p in (web_port, grpc_port) if not port_free(p)]
    if busy:
        print(f"pushlab view: {LOOPBACK}:{busy[0]} is in use (pick another with --port / --grpc-port)",
              file=sys.stderr)
        return 2
    try:
        return serve_web(argv, web_port, grpc_port)
    except (RuntimeError, TimeoutError) as exc:
        print(f"pushlab view: {exc}", file=sys.stderr)
        return 1
