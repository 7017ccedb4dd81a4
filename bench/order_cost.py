#!/usr/bin/python3
"""What the order of body ids costs a step: one saved scene with its spheres renumbered in
spatial, random and their own order (`bench/reorder_bodies.py`), timed window against window
(each alone on one CPU, one after the other, the order of the three rotating by round), and, with
--cache-sim, the simulated L1d/L2 misses a step of each (callgrind, as count_vs_liggghts.py).
Not a test. Run it on an idle machine.

    /usr/bin/python3 bench/order_cost.py --state STATE.yade [--steps 3000] [--warmup 100] [--rounds 4]
                                          [--cache-sim] [--cpu 1] [--out results/bench/order-cost.json]
"""
from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
from drummix.recorder import atomic_write_json, cpu_model, provenance  # noqa: E402

_spec = importlib.util.spec_from_file_location("count_vs_liggghts", REPO / "bench" / "count_vs_liggghts.py")
cv = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cv)

ORDERS = ("same", "spatial", "random")
COUNTED = 60  # steps counted under the cache simulation


def reorder(state: Path, order: str, out: Path) -> Path:
    cv.run_yade("reorder_bodies.py", str(state), str(out), order)
    if not out.exists():
        raise RuntimeError(f"reorder_bodies.py {order} wrote no {out}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    cv.window_arguments(ap, "a saved scene with spheres", 3000, "steps timed per window", 4,
                        f"rounds of three windows (with --cache-sim, {COUNTED} steps of each counted too)")
    a = ap.parse_args(argv)
    cv.check_window_arguments(ap, a)
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="order-cost-") as tmp:
        states = {o: reorder(a.state.resolve(), o, Path(tmp) / f"{o}.yade") for o in ORDERS}
        rows = []
        for k in range(a.rounds):
            rates = {o: cv.ab.window(REPO, states[o], a.steps, a.warmup, cpu=a.cpu)["particle_steps_per_second"]
                     for o in ORDERS[k % 3:] + ORDERS[:k % 3]}
            rows.append(dict(round=k, **rates))
            print(f"round {k}: " + ", ".join(f"{o} {rates[o]:.3g}" for o in ORDERS), flush=True)
        counts = {}
        if a.cache_sim:
            for o in ORDERS:
                c = cv.count_ours(states[o], COUNTED, a.warmup, Path(tmp), cv.CACHE_SIM)
                counts[o] = {k: v / c["steps"] for k, v in c.items() if k in ("instructions", *cv.DERIVED)}
                print(f"{o}: " + ", ".join(f"{v / 1e3:.1f} k {k.replace('_', ' ')}" for k, v in counts[o].items()) + " a step",
                      flush=True)
    ratios = {o: statistics.median(r[o] / r["same"] for r in rows) for o in ("spatial", "random")}
    ratios["spatial_per_random"] = statistics.median(r["spatial"] / r["random"] for r in rows)
    print("median ratios: " + ", ".join(f"{k} {v:.3f}" for k, v in ratios.items()))
    result = dict(provenance=provenance(sys.argv if argv is None else ["bench/order_cost.py", *argv]), cpu=cpu_model(),
                  state=str(a.state), steps=a.steps, warmup=a.warmup, windows=rows, median_ratios=ratios,
                  per_step=counts, wall_seconds=time.time() - t0)
    if a.out:
        atomic_write_json(a.out, result)
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
