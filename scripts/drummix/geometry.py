"""Facet meshes of a cylindrical drum with flat radial baffles (numpy only).

Frame: the drum axis is the y axis through (center_x, center_z); y runs over [0, L]. A mesh is
a :class:`Mesh`: triangles (n, 3, 3) [m] with a part tag per triangle ("shell", "baffle<i>",
"cap0", "cap1"). Triangle normals (right-hand rule) point into the drum's free space.
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .presets import ParameterError, check_range


@dataclass(frozen=True)
class DrumGeometry:
    radius: float = 0.2  # R [m]
    length: float = 0.06  # L [m]
    baffle_count: int = 4  # N_b [-]
    baffle_ratio: float = 0.5  # L_b / R [-]
    baffle_thickness: float = 0.0  # [m]; 0: one double-sided plate
    segments: int = 0  # circumferential facets; 0: from max_deviation
    max_deviation: float = 7e-5  # largest polygon-circle gap [m] (default: 1 % of d_p = 7 mm)
    axial_segments: int = 1  # rings along the axis (facets spanning L/n)
    end_caps: bool = False
    center_x: float = 0.0  # [m]
    center_z: float = 0.0  # [m]

    def validate(self) -> None:
        check_range("radius", self.radius, self.radius > 0, "> 0 m")
        check_range("length", self.length, self.length > 0, "> 0 m")
        check_range("baffle_count", self.baffle_count, self.baffle_count >= 0, ">= 0")
        check_range("baffle_ratio", self.baffle_ratio, 0 <= self.baffle_ratio < 1, "0 <= L_b/R < 1")
        check_range("baffle_thickness", self.baffle_thickness, 0 <= self.baffle_thickness < 0.5 * self.radius,
                    "0 <= thickness < R/2 m")
        check_range("segments", self.segments, self.segments == 0 or self.segments >= 8, "0 (automatic) or >= 8")
        check_range("max_deviation", self.max_deviation, 0 < self.max_deviation < self.radius, "0 < deviation < R m")
        check_range("axial_segments", self.axial_segments, self.axial_segments >= 1, ">= 1")

    def circumferential_segments(self) -> int:
        """Segment count: explicit, or the smallest whose sagitta R (1 - cos(pi/N)) is below
        max_deviation, rounded up to a multiple of the baffle count so baffles sit on vertices."""
        if self.segments:
            n = self.segments
        else:
            n = max(8, math.ceil(math.pi / math.acos(1 - self.max_deviation / self.radius)))
        if self.baffle_count > 0:
            n = self.baffle_count * math.ceil(n / self.baffle_count)
        return n

    def baffle_angles(self) -> np.ndarray:
        """Angles [rad] of the baffles about the axis, measured from +x towards +z."""
        return np.array([2 * math.pi * i / self.baffle_count for i in range(self.baffle_count)])


def baffle_segments(g: DrumGeometry) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Each baffle's mid-plane in the transverse (x, z) plane as a (base, tip) segment [m]."""
    out = []
    if g.baffle_ratio > 0:
        for phi in g.baffle_angles():
            c, s = math.cos(phi), math.sin(phi)
            r_tip = g.radius * (1 - g.baffle_ratio)
            out.append(((g.center_x + g.radius * c, g.center_z + g.radius * s), (g.center_x + r_tip * c, g.center_z + r_tip * s)))
    return out


def distance_to_segments(x: np.ndarray, z: np.ndarray, segments) -> np.ndarray:
    """Distance [m] of points (x, z) to the nearest of the segments (inf without segments)."""
    d = np.full(np.shape(x), np.inf)
    p = np.stack([np.asarray(x, dtype=float), np.asarray(z, dtype=float)], axis=-1)
    for a, b in segments:
        a, b = np.array(a), np.array(b)
        ab = b - a
        t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(p - (a + t[..., None] * ab), axis=-1))
    return d


@dataclass
class Mesh:
    triangles: np.ndarray  # (n, 3, 3) [m]
    parts: np.ndarray  # (n,) str

    def __len__(self) -> int:
        return len(self.triangles)

    def normals(self) -> np.ndarray:
        a, b, c = self.triangles[:, 0], self.triangles[:, 1], self.triangles[:, 2]
        n = np.cross(b - a, c - a)
        with np.errstate(invalid="ignore", divide="ignore"):  # a degenerate triangle: NaN, refused on reading
            return n / np.linalg.norm(n, axis=1)[:, None]

    def select(self, prefix: str) -> "Mesh":
        m = np.char.startswith(self.parts.astype(str), prefix)
        return Mesh(self.triangles[m], self.parts[m])


def _point(g: DrumGeometry, r: float, phi: float, y: float) -> list[float]:
    return [g.center_x + r * math.cos(phi), y, g.center_z + r * math.sin(phi)]


def _quad(p00, p01, p11, p10, inward) -> list[list[list[float]]]:
    """Two triangles of the quad p00-p01-p11-p10, ordered so their normal points along inward."""
    t1, t2 = [p00, p01, p11], [p00, p11, p10]
    n = np.cross(np.subtract(t1[1], t1[0]), np.subtract(t1[2], t1[0]))
    if np.dot(n, inward) < 0:
        t1, t2 = [p00, p11, p01], [p00, p10, p11]
    return [t1, t2]


def drum_mesh(g: DrumGeometry) -> Mesh:
    """Shell, baffles and optional end caps as one mesh."""
    g.validate()
    n = g.circumferential_segments()
    ys = np.linspace(0.0, g.length, g.axial_segments + 1)
    tris: list = []
    parts: list[str] = []
    for i in range(n):
        a0, a1 = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
        mid = 0.5 * (a0 + a1)
        inward = [-math.cos(mid), 0.0, -math.sin(mid)]
        for y0, y1 in zip(ys[:-1], ys[1:]):
            q = _quad(_point(g, g.radius, a0, y0), _point(g, g.radius, a0, y1), _point(g, g.radius, a1, y1),
                      _point(g, g.radius, a1, y0), inward)
            tris += q
            parts += ["shell"] * 2
    r_tip = g.radius * (1 - g.baffle_ratio)
    if g.baffle_ratio > 0:
        for b, phi in enumerate(g.baffle_angles()):
            radial = np.array([math.cos(phi), 0.0, math.sin(phi)])
            tangent = np.array([-math.sin(phi), 0.0, math.cos(phi)])
            # Thick baffle: two side plates offset by +-t/2 and a tip face. The side plates end
            # where they meet the polygonal wall near the base (at radius ~R: the gap is < t^2/8R).
            h = 0.5 * g.baffle_thickness
            faces = [(0.0, +1)] if h == 0 else [(+h, +1), (-h, -1)]
            for y0, y1 in zip(ys[:-1], ys[1:]):
                for off, side in faces:
                    base, tip = g.radius * radial + off * tangent, r_tip * radial + off * tangent
                    pts = [[g.center_x + p[0], y, g.center_z + p[2]] for p, y in ((base, y0), (base, y1), (tip, y1), (tip, y0))]
                    tris += _quad(*pts, inward=side * tangent if h else tangent)
                    parts += [f"baffle{b}"] * 2
                if h:
                    p = [[g.center_x + v[0], y, g.center_z + v[2]] for v, y in
                         ((r_tip * radial + h * tangent, y0), (r_tip * radial + h * tangent, y1),
                          (r_tip * radial - h * tangent, y1), (r_tip * radial - h * tangent, y0))]
                    tris += _quad(*p, inward=-radial)
                    parts += [f"baffle{b}"] * 2
    if g.end_caps:
        for cap, (y, inward) in enumerate(((0.0, [0, 1, 0]), (g.length, [0, -1, 0]))):
            c = [g.center_x, y, g.center_z]
            for i in range(n):
                a0, a1 = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
                t = [c, _point(g, g.radius, a0, y), _point(g, g.radius, a1, y)]
                if np.dot(np.cross(np.subtract(t[1], t[0]), np.subtract(t[2], t[0])), inward) < 0:
                    t = [t[0], t[2], t[1]]
                tris.append(t)
                parts.append(f"cap{cap}")
    return Mesh(np.array(tris, dtype=float), np.array(parts))


# --- STL ---------------------------------------------------------------------------------------
# Our own reader and writer rather than Debian's python3-stl (numpy-stl 2.9): we need the part
# names (ASCII: one solid per part; binary: a part code in each triangle's attribute word) and
# refusals that name the line or triangle of a broken file.
BINARY_PART_CODES = {"shell": 0}  # baffle<i> -> 100 + i, cap<i> -> 200 + i, anything else: 1


def _part_code(part: str) -> int:
    for prefix, base in (("baffle", 100), ("cap", 200)):
        if part.startswith(prefix) and part[len(prefix):].isdigit():
            return base + int(part[len(prefix):])
    return BINARY_PART_CODES.get(part, 1)


def _part_name(code: int) -> str:
    if code == 0:
        return "shell"
    if 100 <= code < 200:
        return f"baffle{code - 100}"
    if 200 <= code < 300:
        return f"cap{code - 200}"
    return "wall"


def write_stl(mesh: Mesh, path: str | os.PathLike, name: str = "drum", binary: bool = False) -> None:
    """STL, written atomically: ASCII with one solid per part (so parts survive a round trip), or
    binary (a fifth of the size) with each triangle's part as a code in its attribute word."""
    path = Path(path)
    normals = mesh.normals()
    if binary:
        rec = np.zeros(len(mesh), dtype=_BINARY_DTYPE)
        rec["normal"] = normals
        rec["vertices"] = mesh.triangles
        rec["attr"] = [_part_code(p) for p in mesh.parts.tolist()]
        header = f"drummix binary STL {name}: attribute = part code".encode().ljust(80, b" ")[:80]
        data = header + np.uint32(len(mesh)).tobytes() + rec.tobytes()
    else:
        lines = []
        for part in dict.fromkeys(mesh.parts.tolist()):
            lines.append(f"solid {name}:{part}")
            for t, nrm in zip(mesh.triangles[mesh.parts == part], normals[mesh.parts == part]):
                lines.append(f"  facet normal {nrm[0]:.9e} {nrm[1]:.9e} {nrm[2]:.9e}")
                lines.append("    outer loop")
                for v in t:
                    lines.append(f"      vertex {v[0]:.12e} {v[1]:.12e} {v[2]:.12e}")
                lines.append("    endloop")
                lines.append("  endfacet")
            lines.append(f"endsolid {name}:{part}")
        data = ("\n".join(lines) + "\n").encode()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


_BINARY_DTYPE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def _read_binary(path, raw: bytes) -> tuple[np.ndarray, list[str]]:
    n = int(np.frombuffer(raw, dtype="<u4", count=1, offset=80)[0])
    if len(raw) != 84 + 50 * n:
        raise ParameterError(f"mesh file {path}: binary STL of {n} triangles should be {84 + 50 * n} bytes, "
                             f"is {len(raw)} (truncated or not an STL)")
    rec = np.frombuffer(raw, dtype=_BINARY_DTYPE, count=n, offset=84)
    # float32 in the file: the vertices of a binary STL are only good to ~1e-7 relative.
    return rec["vertices"].astype(float), [_part_name(int(c)) for c in rec["attr"]]


def _read_ascii(path, text: str) -> tuple[list, list[str]]:
    tris, parts, cur, part = [], [], [], "mesh"
    for lineno, raw in enumerate(text.splitlines(), 1):
        w = raw.split()
        if not w:
            continue
        if w[0] == "solid":
            part = w[1].split(":", 1)[-1] if len(w) > 1 else "mesh"
        elif w[0] == "vertex":
            try:
                v = [float(x) for x in w[1:4]]
            except ValueError:
                v = []
            if len(v) != 3 or len(w) != 4 or not all(math.isfinite(x) for x in v):
                raise ParameterError(f"mesh file {path}, line {lineno}: bad vertex {raw.strip()!r}")
            cur.append(v)
        elif w[0] == "endloop":
            if len(cur) != 3:
                raise ParameterError(f"mesh file {path}, line {lineno}: a facet has {len(cur)} vertices, not 3")
            tris.append(cur)
            parts.append(part)
            cur = []
    return tris, parts


def read_stl(path: str | os.PathLike, scale: float = 1.0) -> Mesh:
    """Read an STL, binary or ASCII (as written by :func:`write_stl`, or any STL: an ASCII file's
    parts are its solids), with coordinates multiplied by ``scale`` (0.001 for a mesh in mm).
    Refuses files that do not parse, with the line, and triangles that are degenerate or not
    finite, with their number."""
    check_range("mesh scale", scale, math.isfinite(scale) and scale > 0, "> 0 (0.001 for a mesh in millimetres)")
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ParameterError(f"mesh file {path}: cannot read ({exc})") from exc
    is_ascii = raw.lstrip()[:5].lower() == b"solid" and b"facet" in raw[:4096]
    if not is_ascii and len(raw) >= 84:
        tris, parts = _read_binary(path, raw)
    else:
        try:
            tris, parts = _read_ascii(path, raw.decode())
        except UnicodeDecodeError as exc:
            raise ParameterError(f"mesh file {path}: neither a binary STL nor ASCII text ({exc})") from exc
    t = np.array(tris, dtype=float).reshape(-1, 3, 3) * scale
    if len(t) == 0:
        raise ParameterError(f"mesh file {path}: no facets found (not an STL?)")
    bad = ~np.isfinite(t).all(axis=(1, 2))
    area2 = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    edge = np.max(np.linalg.norm(t - np.roll(t, 1, axis=1), axis=2), axis=1)
    degenerate = ~bad & (area2 <= 1e-9 * edge**2)
    for mask, what in ((bad, "has a coordinate that is not a finite number"), (degenerate, "is degenerate (zero area)")):
        if mask.any():
            i = int(np.argmax(mask))
            raise ParameterError(f"mesh file {path}: triangle {i + 1} of {len(t)} {what}: {t[i].tolist()}")
    return Mesh(t, np.array(parts))


PAPER_VARIANTS = {
    "baffle_ratios": [0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75],
    "baffle_counts": [1, 2, 4, 6],
}


# periodic/: three axial rings, open ends (no facet spans half the period), for the default
# axially periodic run; capped/: one ring and both end caps, for --end-walls.
MESH_MODES = {"periodic": dict(axial_segments=3, end_caps=False), "capped": dict(axial_segments=1, end_caps=True)}


def paper_variant_name(count: int, ratio: float) -> str:
    return "drum_R200_L60_nb0.stl" if ratio == 0 else f"drum_R200_L60_nb{count}_lb{ratio:.3f}.stl"


def write_paper_meshes(out_dir: str | os.PathLike) -> list[Path]:
    """The paper's drum variants (R = 200 mm, L = 60 mm) for every baffle count and length, as
    binary STL, in out_dir/periodic/ and out_dir/capped/ (see MESH_MODES)."""
    written = []
    for mode, kw in MESH_MODES.items():
        out = Path(out_dir) / mode
        out.mkdir(parents=True, exist_ok=True)
        for count in PAPER_VARIANTS["baffle_counts"]:
            for ratio in PAPER_VARIANTS["baffle_ratios"]:
                p = out / paper_variant_name(count, ratio)
                if p in written:
                    continue
                write_stl(drum_mesh(DrumGeometry(baffle_count=count if ratio else 0, baffle_ratio=ratio, **kw)), p,
                          binary=True)
                written.append(p)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="drummix geometry", description="Write drum meshes as STL.")
    ap.add_argument("--paper-variants", metavar="DIR",
                    help="write every paper variant (N_b = 1, 2, 4, 6; L_b/R = 0..0.75) into DIR/periodic and DIR/capped")
    ap.add_argument("--binary", action="store_true", help="with --out: binary STL instead of ASCII")
    ap.add_argument("--out", help="one mesh: output STL path")
    ap.add_argument("--radius", type=float, default=0.2, help="drum radius R [m] (default 0.2)")
    ap.add_argument("--length", type=float, default=0.06, help="drum length L [m] (default 0.06)")
    ap.add_argument("--baffles", type=int, default=4, help="baffle count N_b (default 4)")
    ap.add_argument("--baffle-ratio", type=float, default=0.5, help="baffle length L_b/R [-], in [0, 1) (default 0.5)")
    ap.add_argument("--thickness", type=float, default=0.0, help="baffle thickness [m]; 0: a plate (default 0)")
    ap.add_argument("--segments", type=int, default=0, help="circumferential segments; 0: automatic (default 0)")
    ap.add_argument("--end-caps", action="store_true", help="close both ends")
    ap.add_argument("--axial-segments", type=int, default=1,
                    help="rings along the axis, >= 3 for an axially periodic YADE cell: no facet may span half of it (default 1)")
    a = ap.parse_args(argv)
    try:
        if a.paper_variants:
            for p in write_paper_meshes(a.paper_variants):
                print(p)
        elif a.out:
            write_stl(drum_mesh(DrumGeometry(a.radius, a.length, a.baffles, a.baffle_ratio, a.thickness, a.segments,
                                             axial_segments=a.axial_segments, end_caps=a.end_caps)), a.out, binary=a.binary)
        else:
            ap.error("give --paper-variants DIR or --out FILE")
    except ParameterError as exc:
        ap.exit(2, f"error: {exc}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
