"""A scene saved by an earlier build, loaded by this one; run as
``bin/yade -n -x saved_cases.py CASE OUT.json '{"param": value}'``.

case_make writes the file (tests/python/data/, committed): the tiny periodic drum of the Verlet
tests, 300 steps into its rotation, so that it holds every drummix class a drum scene saves
(the contact physics of real contacts included). case_load loads it and steps on."""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from yade import O  # noqa: E402

import verlet_cases  # noqa: E402


def classes():
    engines = sorted({type(e).__name__ for e in O.engines})
    phys = sorted({type(i.phys).__name__ for i in O.interactions if i.isReal})
    return engines, phys


def case_make(p):
    verlet_cases.prepare(dict(scene="drum_periodic", warm=300, length=0.035), p["path"])
    engines, phys = classes()
    return dict(engines=engines, phys=phys, real=O.interactions.countReal())


def case_load(p):
    O.load(p["path"])
    engines, phys = classes()
    real0, iter0 = O.interactions.countReal(), O.iter
    O.run(p["steps"], True)
    pos = [list(b.state.pos) for b in O.bodies if b]
    return dict(engines=engines, phys=phys, real_at_load=real0, steps=O.iter - iter0, real=O.interactions.countReal(),
                finite=all(abs(x) < 1e3 for v in pos for x in v))


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
