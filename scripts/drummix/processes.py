"""The local campaign driver's hold on its processes: one driver per folder (folder_lock), and a
driver stopped by a signal stops yade-batch and every job it started (stopped_by_signals,
stop_jobs), with git commands never cut half-way (deferred)."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

from .presets import ParameterError


class folder_lock:
    """One local driver per campaign folder: a second one is refused (its cases would be run twice)."""

    def __init__(self, root: Path):
        self.path = root / "campaign.lock"

    def __enter__(self):
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(self.path.read_text().strip())
                os.kill(pid, 0)
            except (OSError, ValueError):  # left by a driver that died: take it over
                self.path.unlink(missing_ok=True)
                return self.__enter__()
            raise ParameterError(f"{self.path.parent} is being run by process {pid} (remove {self.path} if it is not)")
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        return self

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)


class stopped_by_signals:
    """While a driver runs, SIGTERM and SIGHUP (a kill, a closed terminal, a scheduler's limit)
    end it as an exception does, so that it stops its jobs on the way out; Python's default
    would end it on the spot and leave yade-batch and its jobs running, unwatched, in a folder a
    new driver would then run the same cases in. Inside `deferred()` (a git command: killed
    half-way it may leave the repository locked) a signal waits until the block ends; once the
    driver is stopping (`hold()`) further ones are ignored, so that the stop is not cut short."""

    SIGNALS = (signal.SIGTERM, signal.SIGHUP)
    _depth = 0
    _pending: list[int] = []

    def __enter__(self):
        self.old = {}
        if threading.current_thread() is threading.main_thread():  # (handlers: main thread only)
            for sig in self.SIGNALS:
                self.old[sig] = signal.signal(sig, self._exit)
        return self

    @classmethod
    def _exit(cls, signum, frame):
        if cls._depth > 0:
            cls._pending.append(signum)
            return
        raise SystemExit(128 + signum)

    def hold(self) -> None:
        for sig in self.old:
            signal.signal(sig, signal.SIG_IGN)

    def __exit__(self, *exc):
        for sig, handler in self.old.items():
            signal.signal(sig, handler)
        type(self)._pending.clear()
        return False


class deferred:
    """A block a SIGTERM or SIGHUP (see stopped_by_signals) does not interrupt: it takes effect after."""

    def __enter__(self):
        stopped_by_signals._depth += 1

    def __exit__(self, *exc):
        stopped_by_signals._depth -= 1
        if stopped_by_signals._depth == 0 and stopped_by_signals._pending:
            raise SystemExit(128 + stopped_by_signals._pending.pop(0))
        return False


def _processes():
    """/proc's folder of every process."""
    return (d for d in Path("/proc").iterdir() if d.name.isdigit())


def _descendants(pid: int) -> list[int]:
    """Every process below pid (from /proc), parents before their children."""
    children: dict[int, list[int]] = {}
    for d in _processes():
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile
        children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(0), []):
            out.append(c)
            todo.append(c)
    return out


def campaign_jobs(root: Path) -> list[int]:
    """The running jobs of the campaign in root: processes whose environment names its yade-batch
    table (yade-batch sets YADE_BATCH=<table>:<line> for each job), whoever their parent now is."""
    key = f"YADE_BATCH={root / 'cases.table'}:".encode()
    out = []
    for d in _processes():
        try:
            if key in (d / "environ").read_bytes():
                out.append(int(d.name))
        except OSError:
            pass  # gone, or not ours to read
    return out


def _signal(pids, sig) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


def stop_jobs(proc: subprocess.Popen, root: Path, wait: float = 60.0) -> None:
    """Stop yade-batch and every job of the campaign (a job's run continues from its checkpoint
    next time). yade-batch does not pass a SIGTERM on and starts the next job as one ends: it is
    frozen first, then its descendants and every process running one of the campaign's lines
    (also ones it left behind if it died) are sent SIGTERM, then it is; what is left after
    `wait` seconds is killed. Returns once none is left, so the folder lock outlives them."""
    alive = proc.poll() is None
    if alive:
        _signal([proc.pid], signal.SIGSTOP)
    targets = set(campaign_jobs(root)) | (set(_descendants(proc.pid)) if alive else set())
    _signal(targets, signal.SIGTERM)
    if alive:
        _signal([proc.pid], signal.SIGTERM)
        _signal([proc.pid], signal.SIGCONT)
    deadline = time.time() + wait
    while (proc.poll() is None or campaign_jobs(root)) and time.time() < deadline:
        time.sleep(0.2)
    if proc.poll() is None:
        proc.kill()
    _signal(campaign_jobs(root), signal.SIGKILL)
    proc.wait()
