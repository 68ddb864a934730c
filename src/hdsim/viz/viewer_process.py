"""The Rerun viewer a recording streams to: spawning it, waiting for it to listen, and
reaping it if it exits at once (no defunct process left, no wait for a viewer that is gone).
``viewer_sink`` is all ``recording.open_recording`` asks of it."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path
from urllib.parse import urlparse

import rerun as rr

from hdsim.viz.viewer import has_display

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
VIEWER_WAIT_S = 1.0  # a missing viewer may cost at most this long
SPAWN_WAIT_S = 20.0  # a viewer just spawned may take this long to listen (software rendering)
ANSWER_WAIT_S = 2.0  # a listening viewer's gRPC server answers HTTP/2's preface within this
# HTTP/2's client connection preface and an empty SETTINGS frame (RFC 9113, 3.4 and 6.5)
_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
_SETTINGS = 4        # the type of the frame a server sends first


def viewer_sink(rec: rr.RecordingStream, mode: str, url: str | None) -> rr.GrpcSink | None:
    """A sink to the viewer of ``mode`` ("spawn": one started here, without a display none;
    "connect": one at ``url``, default ``DEFAULT_URL``), or None, having said in one line why
    the recording goes to its file only."""
    viewer: set[int] = set()              # the spawned viewer's process, where it is known
    if mode == "spawn":
        if not has_display():
            print("rerun: no display to open a viewer on (DISPLAY and WAYLAND_DISPLAY unset); "
                  "recording to file only")
            return None
        before = children()
        try:
            rec.spawn(connect=False, detach_process=True)
        except Exception as exc:  # no viewer binary: keep the file
            print(f"rerun: viewer not started ({exc}); recording to file only")
        viewer = children() - before
    target = url or DEFAULT_URL
    ended = reaper(viewer)
    if listening(target, SPAWN_WAIT_S if mode == "spawn" else VIEWER_WAIT_S, ended):
        if answers_grpc(target, ANSWER_WAIT_S):
            return rr.GrpcSink(target)
        print(f"rerun: {target} accepts connections but gives no gRPC answer within "
              f"{ANSWER_WAIT_S:g} s (not a Rerun viewer); recording to file only")
    elif ended() is not None:
        print(f"rerun: the viewer exited at once (exit code {ended()}); recording to file only")
    else:
        print(f"rerun: no viewer at {target}; recording to file only")
    return None


def _address(url: str) -> tuple[str, int]:
    """(host, port) of a viewer's URL (``rerun+http://host:port/proxy``)."""
    parsed = urlparse(url.replace("rerun+", "", 1))
    return parsed.hostname or "127.0.0.1", parsed.port or 9876


def listening(url: str, wait_s: float, ended=lambda: None) -> bool:
    """Whether something accepts TCP connections at the URL's host and port within wait_s,
    unless ``ended()`` says first that the viewer it waits for has exited."""
    host, port = _address(url)
    deadline = time.monotonic() + wait_s
    while ended() is None:
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return ended() is None               # not a viewer's last moment
        except OSError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)
    return False


def answers_grpc(url: str, wait_s: float) -> bool:
    """Whether the server at the URL's host and port answers HTTP/2's preface with its
    SETTINGS frame within ``wait_s``, as a Rerun viewer's gRPC server does at once: one that
    accepts and never answers would hold the recording's flush, and the process, for ever."""
    try:
        with socket.create_connection(_address(url), timeout=wait_s) as conn:
            conn.sendall(_PREFACE)
            header = b""
            deadline = time.monotonic() + wait_s
            while len(header) < 9 and (left := deadline - time.monotonic()) > 0:
                conn.settimeout(left)
                chunk = conn.recv(9 - len(header))
                if not chunk:
                    return False
                header += chunk
            return len(header) == 9 and header[3] == _SETTINGS
    except OSError:                           # refused, reset, timed out
        return False


def children() -> set[int]:
    """This process's child processes (Linux's /proc; elsewhere none are known)."""
    pids: set[int] = set()
    for path in Path("/proc/self/task").glob("*/children"):
        try:
            pids.update(int(pid) for pid in path.read_text().split())
        except OSError:
            pass
    return pids


def reaper(pids: set[int]):
    """A function that reaps whichever of ``pids`` has exited (no defunct process left) and
    returns the exit code of the first (None while all run)."""
    codes: list[int] = []

    def ended() -> int | None:
        for pid in list(pids):
            try:
                done, status = os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:               # not ours to wait for
                pids.discard(pid)
                continue
            if done:
                pids.discard(pid)
                codes.append(os.waitstatus_to_exitcode(status))
        return codes[0] if codes else None

    return ended
