"""Drum meshes: radii, baffle tips, normals, STL round trip, committed paper variants."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drummix.geometry import DrumGeometry, Mesh, drum_mesh, read_stl, write_paper_meshes, write_stl
from drummix.presets import ParameterError

REPO = Path(__file__).resolve().parents[2]


def radial(points, g):
    return np.hypot(points[..., 0] - g.center_x, points[..., 2] - g.center_z)


def test_segments_keep_polygon_within_one_percent_of_particle_diameter():
    g = DrumGeometry(baffle_count=6)
    n = g.circumferential_segments()
    assert n % 6 == 0
    sagitta = g.radius * (1 - math.cos(math.pi / n))
    assert sagitta < 0.01 * 7e-3
    # and one segment fewer (in steps of N_b) would not do
    m = n - 6
    assert g.radius * (1 - math.cos(math.pi / m)) >= 0.01 * 7e-3 or m < 8


def test_shell_vertices_on_the_circle_and_normals_point_inward():
    g = DrumGeometry(center_x=0.25, center_z=0.3)
    m = drum_mesh(g)
    shell = m.select("shell")
    assert np.allclose(radial(shell.triangles, g), g.radius, rtol=1e-12)
    c = shell.triangles.mean(axis=1)
    to_axis = np.stack([g.center_x - c[:, 0], np.zeros(len(c)), g.center_z - c[:, 2]], axis=1)
    assert (np.einsum("ij,ij->i", shell.normals(), to_axis) > 0).all()
    assert np.allclose(shell.triangles[..., 1].min(), 0) and np.allclose(shell.triangles[..., 1].max(), g.length)


@pytest.mark.parametrize("count,ratio", [(1, 0.25), (4, 0.5), (6, 0.75)])
def test_baffle_tips_and_angles(count, ratio):
    g = DrumGeometry(baffle_count=count, baffle_ratio=ratio)
    m = drum_mesh(g)
    for b, phi in enumerate(g.baffle_angles()):
        tri = m.select(f"baffle{b}").triangles
        r = radial(tri, g)
        assert r.min() == pytest.approx(g.radius * (1 - ratio), rel=1e-12)
        assert r.max() == pytest.approx(g.radius, rel=1e-12)
        ang = np.arctan2(tri[..., 2] - g.center_z, tri[..., 0] - g.center_x)
        assert np.allclose(np.mod(ang - phi + math.pi, 2 * math.pi) - math.pi, 0, atol=1e-12)
        # a zero-thickness baffle is one plate whose normal is tangential
        n = m.select(f"baffle{b}").normals()
        assert np.allclose(np.abs(n @ np.array([-math.sin(phi), 0, math.cos(phi)])), 1)


def test_thick_baffle_faces_point_out_of_the_baffle():
    g = DrumGeometry(baffle_count=1, baffle_ratio=0.5, baffle_thickness=0.01)
    m = drum_mesh(g).select("baffle0")
    c = m.triangles.mean(axis=1)
    mid_plane = np.array([g.radius * 0.75, 0, 0])
    out = c - mid_plane
    out[:, 1] = 0
    assert (np.einsum("ij,ij->i", m.normals(), out) > 0).all()
    assert len(m) == 6  # two sides and the tip, two triangles each


def test_end_caps_close_the_drum():
    g = DrumGeometry(baffle_count=0, baffle_ratio=0.0, end_caps=True)
    m = drum_mesh(g)
    for cap, y, ny in (("cap0", 0.0, 1.0), ("cap1", g.length, -1.0)):
        c = m.select(cap)
        assert np.allclose(c.triangles[..., 1], y)
        assert np.allclose(c.normals()[:, 1], ny)
        # the fan covers the polygon's area, pi R^2 up to the polygon's deficit
        a = 0.5 * np.linalg.norm(np.cross(c.triangles[:, 1] - c.triangles[:, 0], c.triangles[:, 2] - c.triangles[:, 0]), axis=1).sum()
        n = g.circumferential_segments()
        assert a == pytest.approx(0.5 * n * g.radius**2 * math.sin(2 * math.pi / n), rel=1e-12)


def test_axial_rings_split_the_length():
    g = DrumGeometry(axial_segments=3)
    m = drum_mesh(g)
    span = np.ptp(m.triangles[..., 1], axis=1)
    assert np.allclose(span, g.length / 3)


def test_stl_round_trip(tmp_path):
    m = drum_mesh(DrumGeometry(baffle_count=2, baffle_ratio=0.3, baffle_thickness=0.004, end_caps=True))
    p = tmp_path / "d.stl"
    write_stl(m, p)
    back = read_stl(p)
    assert np.allclose(back.triangles, m.triangles, rtol=1e-11, atol=1e-14)
    assert (back.parts == m.parts).all()


@pytest.mark.parametrize("kw,name", [(dict(baffle_ratio=1.0), "baffle_ratio"), (dict(baffle_count=-1), "baffle_count"),
                                     (dict(radius=0.0), "radius"), (dict(segments=3), "segments")])
def test_bad_geometry_is_refused(kw, name):
    with pytest.raises(ParameterError, match=name):
        drum_mesh(DrumGeometry(**kw))


def test_bad_mesh_file_is_refused(tmp_path):
    p = tmp_path / "bad.stl"
    p.write_text("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 zero\n")
    with pytest.raises(ParameterError, match="bad vertex"):
        read_stl(p)
    p.write_text("not an stl at all")
    with pytest.raises(ParameterError, match="no facets"):
        read_stl(p)


def test_committed_paper_meshes_regenerate_identically(tmp_path):
    """meshes/ is made by `bin/drummix geometry --paper-variants meshes` (README)."""
    written = write_paper_meshes(tmp_path)
    committed = sorted((REPO / "meshes").rglob("*.stl"))
    assert sorted(str(p.relative_to(tmp_path)) for p in written) == [str(p.relative_to(REPO / "meshes")) for p in committed]
    for p in written:
        assert p.read_bytes() == (REPO / "meshes" / p.relative_to(tmp_path)).read_bytes(), p.name


def test_binary_stl_round_trip_and_scale(tmp_path):
    """Binary STL keeps the parts (attribute codes) and the vertices to float32 (~1e-7 relative);
    a millimetre mesh read with scale 0.001 is the metre mesh."""
    m = drum_mesh(DrumGeometry(baffle_count=2, baffle_ratio=0.3, baffle_thickness=0.004, end_caps=True))
    p = tmp_path / "d.stl"
    write_stl(m, p, binary=True)
    assert p.stat().st_size == 84 + 50 * len(m)
    back = read_stl(p)
    assert np.allclose(back.triangles, m.triangles, rtol=2e-7, atol=1e-9)
    assert (back.parts == m.parts).all()
    mm = Mesh(m.triangles * 1000.0, m.parts)
    write_stl(mm, tmp_path / "mm.stl")
    assert np.allclose(read_stl(tmp_path / "mm.stl", scale=0.001).triangles, m.triangles, rtol=1e-11, atol=1e-14)
    with pytest.raises(ParameterError, match="mesh scale"):
        read_stl(p, scale=0.0)


def test_broken_meshes_are_refused_with_the_triangle_or_line(tmp_path):
    m = drum_mesh(DrumGeometry(baffle_count=0, baffle_ratio=0.0, segments=8))
    t = m.triangles.copy()
    t[5, 2] = t[5, 1]  # triangle 6 degenerate
    write_stl(Mesh(t, m.parts), tmp_path / "deg.stl", binary=True)
    with pytest.raises(ParameterError, match=r"triangle 6 of 16 is degenerate"):
        read_stl(tmp_path / "deg.stl")
    raw = (tmp_path / "deg.stl").read_bytes()
    (tmp_path / "short.stl").write_bytes(raw[:-7])
    with pytest.raises(ParameterError, match="truncated"):
        read_stl(tmp_path / "short.stl")
    (tmp_path / "nan.stl").write_text("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 nan\n")
    with pytest.raises(ParameterError, match="line 5: bad vertex"):
        read_stl(tmp_path / "nan.stl")


def test_baffle_segments_and_distances():
    from drummix.geometry import baffle_segments, distance_to_segments
    g = DrumGeometry(radius=0.2, baffle_count=4, baffle_ratio=0.5)
    seg = baffle_segments(g)
    assert len(seg) == 4
    assert np.allclose(seg[0], ((0.2, 0.0), (0.1, 0.0)))
    d = distance_to_segments(np.array([0.15, 0.05, 0.0]), np.array([0.01, 0.0, 0.0]), seg)
    assert d == pytest.approx([0.01, 0.05, 0.1])  # above a plate; beyond its tip; the axis
    assert np.isinf(distance_to_segments(np.zeros(2), np.zeros(2), [])).all()


def test_bed_height_holds_the_particle_volume():
    from drummix.presets import DrumPreset
    from drummix.scene import bed_height
    p = DrumPreset(n_particles=5500)
    R, L, r = p.drum_radius, p.drum_length, p.particle_diameter / 2
    # a bed holding the drum's half volume at solid fraction 0.6 stands at the axis
    half = DrumPreset(n_particles=int(round(0.6 * 0.5 * math.pi * R**2 * L / (4 / 3 * math.pi * r**3))))
    assert bed_height(half) == pytest.approx(R, rel=1e-3)
    h = bed_height(p)
    assert 0 < h < R


def test_every_shipped_mesh_loads_in_its_run_mode_and_is_refused_in_the_other():
    """meshes/periodic/ fits the axially periodic run, meshes/capped/ the --end-walls run; each is
    refused in the other mode with the remedy named (a YADE run of each mode: test_main_job)."""
    from drummix.scene import load_mesh
    g = DrumGeometry(radius=0.2, length=0.06)
    periodic = sorted((REPO / "meshes" / "periodic").glob("*.stl"))
    capped = sorted((REPO / "meshes" / "capped").glob("*.stl"))
    assert len(periodic) == len(capped) == 25
    for p in periodic:
        m = load_mesh(str(p), g, periodic=True)
        assert not any(part.startswith("cap") for part in m.parts)
        with pytest.raises(ParameterError, match="end cap"):
            load_mesh(str(p), g, periodic=False)
    for p in capped:
        m = load_mesh(str(p), g, periodic=False)
        assert {"cap0", "cap1"} <= set(m.parts)
        with pytest.raises(ParameterError, match="meshes/periodic"):
            load_mesh(str(p), g, periodic=True)


def test_measured_time_step_limits_are_enforced():
    """results/timestep.md: stable to 0.3 T_R for k <= 1500 J/m^3, to 0.2 T_R above (0.25 failed at
    4500 with the relative model); the default dt of the paper preset is within them."""
    from drummix.presets import paper_preset
    from drummix.scene import check_time_step, dt_limit_fraction, time_step
    assert dt_limit_fraction(0.0) == dt_limit_fraction(1500.0) == 0.3
    assert dt_limit_fraction(4500.0) == dt_limit_fraction(9000.0) == 0.2
    for k in (0.0, 1500.0, 4500.0):
        p = paper_preset(cohesion=k)
        check_time_step(p, time_step(p))  # the default passes
    p = paper_preset(cohesion=4500.0)
    t_r = p.particle.rayleigh_time(0.5 * p.particle_diameter)
    with pytest.raises(ParameterError, match=r"dt=.*0\.2 Rayleigh times, the stable limit measured for cohesion k = 4500"):
        check_time_step(p, 0.25 * t_r)
    check_time_step(p, 0.25 * t_r, measured_limit=False)  # a time-step study may go beyond it
    with pytest.raises(ParameterError, match="hard limit"):
        check_time_step(p, 0.31 * t_r, measured_limit=False)
    check_time_step(paper_preset(cohesion=1500.0), 0.3 * t_r)
