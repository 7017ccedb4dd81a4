"""Crash-safe outputs: atomic files and an append-only CSV time series.

A row is one ``os.write`` of a complete line to a file opened with O_APPEND and is fsync'ed,
so a killed run leaves every finished row intact and never a half-written one that
:func:`read_rows` would take for data.
"""
from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write to a temporary file beside ``path`` and rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name + ".", suffix=".tmp")
    try:
        # mkstemp makes the file private (0600): give it the mode a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True, default=float) + "\n").encode())


class CsvSeries:
    """Append-only CSV with a fixed header; re-opening an existing file checks the header."""

    def __init__(self, path: str | os.PathLike, columns: Sequence[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), [])
            if header != self.columns:
                raise ValueError(f"{self.path}: existing header {header} differs from {self.columns}")
        else:
            atomic_write_bytes(self.path, self._line(self.columns))

    @staticmethod
    def _line(values: Iterable[Any]) -> bytes:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(["" if v is None else (f"{v:.9g}" if isinstance(v, float) else v) for v in values])
        return buf.getvalue().encode()

    @classmethod
    def rewrite(cls, path: str | os.PathLike, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> "CsvSeries":
        """Replace the file atomically by the header and ``rows`` (e.g. those before a checkpoint)."""
        data = cls._line(columns) + b"".join(cls._line(r.get(c) for c in columns) for r in rows)
        atomic_write_bytes(path, data)
        return cls(path, columns)

    def append(self, row: dict[str, Any]) -> None:
        unknown = set(row) - set(self.columns)
        if unknown:
            raise KeyError(f"unknown columns {sorted(unknown)}")
        data = self._line(row.get(c) for c in self.columns)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            os.write(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)


def replace_section(path: str | os.PathLike, name: str, body: str) -> None:
    """Rewrite what lies between ``<!-- NAME: begin -->`` and ``<!-- NAME: end -->`` in a text
    file (written by hand around it) with ``body``, atomically; ValueError naming the markers if
    the file lacks them (a generated section is never appended to a file unasked)."""
    path = Path(path)
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    text = path.read_text() if path.exists() else ""
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise ValueError(f"{path}: needs one line '{begin}' and, after it, one line '{end}' around the generated section")
    head, rest = text.split(begin, 1)
    tail = rest.split(end, 1)[1]
    atomic_write_bytes(path, (head + begin + "\n" + body.strip("\n") + "\n" + end + tail).encode())


def read_rows(path: str | os.PathLike) -> list[dict[str, str]]:
    """Rows of a :class:`CsvSeries`; a trailing line without its newline (a write cut short)
    is dropped."""
    text = Path(path).read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return list(csv.DictReader(io.StringIO(text)))


def provenance(argv: Sequence[str]) -> dict[str, Any]:
    """Command, commit and dirtiness of the checkout that produced a result."""
    repo = Path(__file__).resolve().parents[2]

    def git(*a: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(repo), *a], capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    # Paths inside the clone are written relative to it, so a result reads the same on any machine.
    def rel(a: str) -> str:
        try:
            return str(Path(a).resolve().relative_to(repo)) if a.startswith("/") else a
        except ValueError:
            return a

    return dict(command=" ".join(rel(a) for a in argv), commit=git("rev-parse", "HEAD") or "unknown",
                dirty=bool(git("status", "--porcelain", "--untracked-files=no")))


def ran_at(summary: dict[str, Any]) -> list[str]:
    """The commits a run ran at: the one it started at, then each one it was resumed at (from a
    checkpoint) that differs from the one before, in order."""
    out: list[str] = []
    for c in [summary.get("commit", "unknown"), *(r.get("commit", "unknown") for r in summary.get("resumed", []))]:
        if not out or out[-1] != c:
            out.append(c)
    return out


def cpu_model() -> str:
    """The machine's CPU as /proc/cpuinfo names it (benchmarks print it beside their figures)."""
    import platform
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
