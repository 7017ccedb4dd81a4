"""bench/thread_wait.py on a made-up `perf script` text: which threads are masters and workers,
and how much of each role's samples were spent waiting in libgomp."""
from __future__ import annotations

import importlib.util
import sys

import pytest

from conftest import REPO

spec = importlib.util.spec_from_file_location("thread_wait", REPO / "bench" / "thread_wait.py")
tw = importlib.util.module_from_spec(spec)
sys.modules["thread_wait"] = tw  # (its dataclasses look their module up)
spec.loader.exec_module(tw)

LIB = "(/work/main/build/lib/libdrummix.so)"
GOMP = "(/usr/lib/x86_64-linux-gnu/libgomp.so.1.0.0)"


def perf_text() -> str:
    """Python's thread 100 (left out), a master 200 (serial collider work, 10 of 200 samples
    waiting), its worker 201 (50 of 200 waiting), and a short-lived thread 300 (5 samples: left out)."""
    lines = [" 100  7f0 _PyEval_EvalFrameDefault (/usr/bin/python3.11)"] * 300
    lines += [" 200  4a0 yade::GridCollider::action " + LIB] * 40
    lines += [" 200  4a1 yade::VerletInteractionLoop::fused<true> " + LIB] * 150
    lines += [" 200  1f6 0x000000000001f622 " + GOMP] * 10
    lines += [" 201  4a1 yade::VerletInteractionLoop::fused<true> " + LIB] * 150
    lines += [" 201  1f6 0x000000000001f622 " + GOMP] * 50
    lines += [" 300  4a1 yade::VerletInteractionLoop::fused<true> " + LIB] * 5
    return "\n".join(lines) + "\n"


def test_masters_workers_and_their_waits(tmp_path, capsys):
    r = tw.roles(tw.parse(perf_text().splitlines()))
    m, w = r["master"], r["worker"]
    assert (m.threads, m.samples, m.waiting) == (1, 200, 10)
    assert (w.threads, w.samples, w.waiting) == (1, 200, 50)
    assert m.wait_share == pytest.approx(0.05) and w.wait_share == pytest.approx(0.25)
    # the serial work heads the list: 40 of the master's 200 samples, none of the worker's
    text = tw.report(r)
    assert "waiting 5.0 %" in text and "waiting 25.0 %" in text
    assert text.splitlines()[3].split()[0] == "20.00" and "GridCollider::action" in text.splitlines()[3]
    f = tmp_path / "samples.txt"
    f.write_text(perf_text())
    assert tw.main([str(f)]) == 0
    assert "workers: 1 threads, 200 samples, waiting 25.0 %" in capsys.readouterr().out


@pytest.mark.parametrize("args,message", [(["none.txt"], "no such file"), (["{f}", "--min-samples", "0"], "--min-samples = 0")])
def test_bad_input_is_refused_by_name(tmp_path, capsys, args, message):
    f = tmp_path / "s.txt"
    f.write_text(perf_text())
    with pytest.raises(SystemExit):
        tw.main([a.format(f=f) if "{f}" in a else str(tmp_path / a) if a.endswith(".txt") else a for a in args])
    assert message in capsys.readouterr().err
