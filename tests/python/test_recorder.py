"""Crash safety of the outputs: a run killed mid-write loses no finished row and leaves no
half-written row or file."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drummix.recorder import CsvSeries, atomic_write_json, read_rows

REPO = Path(__file__).resolve().parents[2]

WRITER = """
import sys, time
sys.path.insert(0, {scripts!r})
from drummix.recorder import CsvSeries
s = CsvSeries({path!r}, ["i", "x"])
i = 0
while True:
    s.append(dict(i=i, x=float(i) / 3))
    i += 1
"""


def test_killed_writer_leaves_only_whole_rows(tmp_path):
    path = tmp_path / "series.csv"
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(scripts=str(REPO / "scripts"), path=str(path))])
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    rows = read_rows(path)
    assert len(rows) > 10
    assert [int(r["i"]) for r in rows] == list(range(len(rows)))  # nothing lost in between
    assert all(float(r["x"]) == pytest.approx(int(r["i"]) / 3, rel=1e-8) for r in rows)


def test_reader_drops_a_cut_line_and_writer_checks_header(tmp_path):
    path = tmp_path / "s.csv"
    s = CsvSeries(path, ["a", "b"])
    s.append(dict(a=1, b=2.5))
    with open(path, "a") as f:
        f.write("2,3.")  # a write cut short by a crash
    assert read_rows(path) == [{"a": "1", "b": "2.5"}]
    with pytest.raises(ValueError, match="header"):
        CsvSeries(path, ["a", "c"])
    with pytest.raises(KeyError):
        s.append(dict(z=1))


def test_atomic_json_never_leaves_a_temporary(tmp_path):
    atomic_write_json(tmp_path / "p.json", {"x": 1})
    with pytest.raises(TypeError):
        atomic_write_json(tmp_path / "p.json", {"x": object()})
    assert (tmp_path / "p.json").read_text().strip().startswith("{")
    assert sorted(os.listdir(tmp_path)) == ["p.json"]


def test_atomic_writes_get_the_mode_of_a_plain_file(tmp_path):
    """Results written atomically are readable by others as a plain open() would make them
    (mkstemp alone leaves them 0600)."""
    import os
    import stat
    from drummix.recorder import atomic_write_bytes
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "r.json", b"{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == 0o644


def test_ran_at_lists_the_start_and_each_different_resumption():
    from drummix.recorder import ran_at
    assert ran_at({"commit": "a"}) == ["a"]
    assert ran_at({"commit": "a", "resumed": [{"commit": "a"}, {"commit": "b"}, {"commit": "b"}, {"commit": "a"}]}) == ["a", "b", "a"]
    assert ran_at({}) == ["unknown"]


def test_replace_section_keeps_the_hand_written_text(tmp_path):
    from drummix.recorder import replace_section
    f = tmp_path / "r.md"
    f.write_text("a\n<!-- x: begin -->\nold\n<!-- x: end -->\nb\n")
    replace_section(f, "x", "\nnew\nlines\n")
    assert f.read_text() == "a\n<!-- x: begin -->\nnew\nlines\n<!-- x: end -->\nb\n"
    replace_section(f, "x", "again")  # idempotent markers
    assert f.read_text() == "a\n<!-- x: begin -->\nagain\n<!-- x: end -->\nb\n"
    for bad in ("no markers\n", "<!-- x: end -->\n<!-- x: begin -->\n", "<!-- x: begin -->\n<!-- x: begin -->\n<!-- x: end -->\n"):
        f.write_text(bad)
        with pytest.raises(ValueError, match="<!-- x: begin -->"):
            replace_section(f, "x", "y")
        assert f.read_text() == bad
