# A saved scene with its spheres renumbered: what the order of body ids costs the step (the loop,
# the law and the integrator read and write per-body arrays by id; a mixed bed's ids are spatially
# random). Run by bin/yade: `bin/yade -n -j 1 -x bench/reorder_bodies.py STATE OUT ORDER [SEED]`.
# ORDER: "spatial" (cells of one diameter along a Z-order curve), "random" (shuffled with SEED,
# default 1) or "same" (the control: every sphere erased and put back at its own id, which all
# three orders share). The spheres keep the same set of ids and every attribute (the Body
# objects themselves are put back); their interactions are erased with them and the collider
# makes them again at the next step (fresh shear history), so compare the three outputs with
# each other, not with STATE. Facets and other bodies are untouched.
import random
import sys

from yade import O

state, out, order = sys.argv[1], sys.argv[2], sys.argv[3]
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 1
if order not in ("spatial", "random", "same"):
    raise SystemExit(f"reorder_bodies.py: ORDER = {order!r} (allowed: spatial, random, same)")
O.load(state)
spheres = [b for b in O.bodies if b and type(b.shape).__name__ == "Sphere"]
if not spheres:
    raise SystemExit(f"reorder_bodies.py: {state} holds no spheres")
ids = sorted(b.id for b in spheres)
cell = 2 * min(b.shape.radius for b in spheres)


def morton(b):
    """Z-order key of the sphere's cell (positions wrapped into the periodic cell if any)."""
    p = O.cell.wrap(b.state.pos) if O.periodic else b.state.pos
    c = [int((p[k] + 1e3) / cell) for k in range(3)]  # + 1 km: non-negative cells
    key = 0
    for bit in range(21):
        for k in range(3):
            key |= ((c[k] >> bit) & 1) << (3 * bit + k)
    return key


if order == "spatial":
    spheres.sort(key=morton)
elif order == "random":
    random.Random(seed).shuffle(spheres)
else:
    spheres.sort(key=lambda b: b.id)
for b in spheres:
    O.bodies.erase(b.id)
for new_id, b in zip(ids, spheres):
    assert O.bodies.insertAtId(b, new_id) == new_id
O.save(out)
print(f"reorder_bodies.py: {len(spheres)} spheres in {order} order over ids {ids[0]}..{ids[-1]} -> {out}", flush=True)
