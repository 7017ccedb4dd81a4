"""Shared fixtures: run a small YADE scene through bin/yade in batch mode and read its JSON."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
YADE = REPO / "bin" / "yade"
CASES = Path(__file__).resolve().parent / "cases"
# A tiny drum run's options (run_drum.py): 100 particles, 0.4 s, records every 0.1 s.
TINY = ["--radius", "0.05", "--length", "0.03", "--particles", "100", "--rpm", "20", "--duration", "0.4",
        "--record-interval", "0.1", "--snapshot-interval", "0.2", "--vtk-interval", "0.2", "--quiet"]
sys.path.insert(0, str(REPO / "scripts"))


class YadeFailed(RuntimeError):
    def __init__(self, proc: subprocess.CompletedProcess):
        super().__init__(f"yade exited {proc.returncode}\nstdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
        self.proc = proc


def run_yade_script(script: Path, *args: str, timeout: float = 300, threads: int = 1) -> subprocess.CompletedProcess:
    """``bin/yade -n -x script args`` with ``threads`` OpenMP threads; returns the finished process."""
    if not YADE.exists() or not (REPO / "build" / "yade.env").exists():
        pytest.fail("drummix is not built: run bash scripts/setup.sh")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    return subprocess.run([str(YADE), "-j", str(threads), "-n", "-x", str(script), *args], capture_output=True,
                          text=True, timeout=timeout, env=env, stdin=subprocess.DEVNULL)


@pytest.fixture
def yade_case(tmp_path):
    """yade_case(module, case, **params) -> dict measured by cases/<module>.py case_<case>."""
    counter = iter(range(10**6))

    def run(module: str, case: str, **params: Any) -> dict:
        out = tmp_path / f"{case}-{next(counter)}.json"
        proc = run_yade_script(CASES / f"{module}.py", case, str(out), json.dumps(params))
        if proc.returncode != 0 or not out.exists():
            raise YadeFailed(proc)
        return json.loads(out.read_text())

    return run


@pytest.fixture(scope="session")
def tiny_drum(tmp_path_factory):
    """A tiny periodic drum (R 0.07 m, L 0.035 m, 300 spheres, k = 4500 J/m^3, relative rolling),
    settled, then 200 steps into its rotation, saved."""
    tmp_path = tmp_path_factory.mktemp("drum")
    make, state = tmp_path / "make.py", tmp_path / "drum.yade"
    make.write_text(f"""
from yade import O
from drummix import scene
from drummix.presets import paper_preset
p = paper_preset(4500.0, rolling_model="relative").with_overrides(drum_radius=0.07, drum_length=0.035, n_particles=300)
ds = scene.build(p)
scene.start_rotation(ds)
O.run(200, True)
O.save({str(state)!r})
""")
    proc = run_yade_script(make)
    assert proc.returncode == 0 and state.exists(), proc.stderr[-2000:]
    return state
