# One timed window of steps from a saved scene, for bench/ab_builds.py (run by a build's own
# bin/yade: `bin/yade -n -j 1 -x bench/window.py STATE STEPS WARMUP [Class.attr=value ...]`). Prints one JSON line:
# particle-steps per second over the window, and a digest of every body's position, velocity,
# spin and orientation at its end (two builds that agree to the last bit print the same digest).
# Options for two windows run at the same time (ab_builds.py --concurrent): --barrier=PATH prints
# "ready" after the warm-up and starts timing once PATH exists; --seconds=S runs until S seconds
# have passed (the steps argument is then the least number of steps), in one O.run.
# --save=PATH saves the scene after the warm-up (a long warm-up ages the process's heap; a fresh
# process loading PATH starts from the same instant with objects allocated anew).
import ast
import hashlib
import json
import os
import sys
import time

from yade import O

state, steps, warmup = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
flags = [a for a in sys.argv[4:] if a.startswith("--")]
options = dict(a[2:].split("=", 1) for a in flags if "=" in a)
if len(options) != len(flags) or set(options) - {"barrier", "seconds", "save"}:
    raise SystemExit(f"window.py: options {flags} (allowed: --barrier=PATH, --seconds=S, --save=PATH)")
O.load(state)
# Further arguments Class.attribute=value: set on every engine of that class (e.g. a collider setting).
for setting in (a for a in sys.argv[4:] if not a.startswith("--")):
    name, value = setting.split("=", 1)
    cls, attr = name.split(".", 1)
    engines = [e for e in O.engines if type(e).__name__ == cls]
    if not engines or not hasattr(engines[0], attr):
        raise SystemExit(f"window.py: {setting}: no engine {cls} with an attribute {attr} in the saved scene")
    for e in engines:
        setattr(e, attr, type(getattr(e, attr))(ast.literal_eval(value)))
if warmup > 0:  # (O.run(0) would run without end)
    O.run(warmup, True)  # the lists and caches of the build under test, not the saved ones
spheres = sum(1 for b in O.bodies if b and type(b.shape).__name__ == "Sphere")
if "save" in options:  # the scene after the warm-up, for a fresh process to take up (renamed last: complete when seen)
    # YADE takes the format and compression from the name's ending: the temporary keeps it.
    final = options["save"]
    tmp = os.path.join(os.path.dirname(final) or ".", ".part-" + os.path.basename(final))
    O.save(tmp)
    os.replace(tmp, final)
if "barrier" in options:
    print("ready", flush=True)
    while not os.path.exists(options["barrier"]):
        time.sleep(0.005)
colliders = [e for e in O.engines if hasattr(e, "numAction")]  # GridCollider, InsertionSortCollider
runs0 = sum(e.numAction for e in colliders)
t0 = time.time()
if "seconds" in options:
    # One O.run without end, stopped once S seconds (and the least number of steps) are done, and
    # polled every millisecond: O.run(n, True) waits in YADE's 40 ms sleeps (pyOmega::wait), idle
    # time that by its source explains most of the 1.2x that chunks of 50 steps cost a window
    # (measured: results/fast-path-history.md, session 18). The stop
    # is the worker's own, after a whole step (O.pause() returns while a step may still run); two
    # steps ahead, since O.iter may move between reading it and setting stopAtIter.
    seconds, iter0 = float(options["seconds"]), O.iter
    O.run()
    time.sleep(seconds)
    while O.iter - iter0 < steps:
        time.sleep(0.001)
    O.stopAtIter = O.iter + 2
    while O.running:
        time.sleep(0.001)
    steps = O.iter - iter0
else:
    # O.run(steps, True) would return up to 40 ms late (see above): polled every millisecond (this
    # script imports nothing of drummix, so any build's bin/yade can run it).
    target = O.iter + steps
    O.run(steps)
    while O.running:
        time.sleep(0.001)
    if O.iter != target:  # an engine raised (O.wait() no longer reports it once the run has stopped)
        raise SystemExit(f"window.py: the run stopped at iteration {O.iter} of {target}: see YADE's error above")
wall = time.time() - t0
digest = hashlib.sha256()
for b in O.bodies:
    if b:
        s = b.state
        digest.update(repr((tuple(s.pos), tuple(s.vel), tuple(s.angVel), tuple(s.ori))).encode())
print(json.dumps(dict(state=state, steps=steps, warmup=warmup, particles=spheres, wall=wall, omp_threads=O.numThreads,
                      collider_runs=sum(e.numAction for e in colliders) - runs0,
                      settings=[a for a in sys.argv[4:] if not a.startswith("--")],
                      particle_steps_per_second=spheres * steps / wall, digest=digest.hexdigest())), flush=True)
