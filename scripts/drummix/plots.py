"""Figures a reader of the paper expects (matplotlib, no display needed)."""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .recorder import atomic_write_bytes


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (no display on batch machines)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: str | Path, dpi: int = 150) -> None:
    """Write ``fig`` as PNG atomically (never a half-written picture) and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())


def mark_if_empty(ax, text: str = "no finished runs yet") -> bool:
    """Say so in a panel that got no data (a partial campaign), instead of leaving bare axes."""
    if ax.has_data():
        return False
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.4")
    return True


def draw_drum(ax, radius: float, baffle_angles: Sequence[float], baffle_ratio: float, angle: float) -> None:
    """The drum wall and its baffles [mm], turned by ``angle`` in the view."""
    t = np.linspace(0, 2 * math.pi, 400)
    ax.plot(radius * np.cos(t) * 1e3, radius * np.sin(t) * 1e3, color="0.3", lw=2)
    for phi in baffle_angles:
        a = phi + angle
        r0, r1 = radius, radius * (1 - baffle_ratio)
        ax.plot([r0 * math.cos(a) * 1e3, r1 * math.cos(a) * 1e3], [r0 * math.sin(a) * 1e3, r1 * math.sin(a) * 1e3],
                color="tab:red", lw=3, solid_capstyle="butt")


LAYER_PALETTE = np.array([[0.1, 0.1, 0.1], [1.0, 0.85, 0.0], [0.2, 0.5, 0.9], [0.9, 0.3, 0.3]])
LAYER_NAMES = {0: "lower layer at start", 1: "upper layer at start"}


def draw_particles(ax, x, z, colors, size: float) -> list:
    """Particles [m, drawn in mm] coloured by layer, in a random (fixed) order: in id order, which
    follows the starting height, one layer would be painted over the other through the drum's
    depth and look like it dominates. Returns legend handles for the colours present."""
    from matplotlib.lines import Line2D
    x, z, colors = np.asarray(x), np.asarray(z), np.asarray(colors)
    order = np.random.default_rng(0).permutation(len(x))
    ax.scatter(x[order] * 1e3, z[order] * 1e3, s=size, c=LAYER_PALETTE[colors[order] % 4], edgecolors="none")
    return [Line2D([], [], ls="", marker="o", color=LAYER_PALETTE[c], label=LAYER_NAMES.get(c, f"colour {c}"))
            for c in sorted(set(int(c) % 4 for c in colors))]


def snapshot(path, x, z, colors, radius: float, particle_diameter: float, baffle_angles=(), baffle_ratio=0.0,
             angle: float = 0.0, title: str = "") -> None:
    """Transverse section: particles (projected along the axis) coloured by layer, with the
    drum and baffles at the drum's current angle (the paper's Fig. 2). Lengths in mm.
    ``angle`` is the drum's rotation about +y; in the (x, z) view that turns points clockwise."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    # marker area in points^2 matching the particle diameter at this figure scale
    size_pt = particle_diameter / (2.4 * radius) * 5 * 72
    ax.legend(handles=draw_particles(ax, x, z, colors, size_pt**2), loc="upper right", fontsize=7, framealpha=0.8)
    draw_drum(ax, radius, baffle_angles, baffle_ratio, -angle)
    lim = 1.08 * radius * 1e3
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(title)
    save(fig, path)


def index_curve(path, t, values: dict[str, Sequence[float]], threshold: float | None = None,
                t_mix: dict[str, float | None] | None = None, revolutions_per_second: float | None = None,
                ylabel: str = "mixing index [-]") -> None:
    """Index against time [s], the threshold as a dashed line and t_R marked per index."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, v in values.items():
        line, = ax.plot(t, v, label=name)
        tm = (t_mix or {}).get(name)
        if tm is not None:
            ax.axvline(tm, color=line.get_color(), ls=":", lw=1)
            ax.annotate(f"$t_R$ = {tm:.1f} s", (tm, threshold or 0.5), textcoords="offset points", xytext=(4, -14),
                        color=line.get_color(), fontsize=8)
    if threshold is not None:
        ax.axhline(threshold, color="0.4", ls="--", lw=1, label=f"threshold {threshold:g}")
    ax.set_xlabel("time since rotation started [s]")
    ax.set_ylabel(ylabel)
    ax.set_ylim(-0.05, 1.1)
    if revolutions_per_second:
        sec = ax.secondary_xaxis("top", functions=(lambda s: s * revolutions_per_second, lambda r: r / revolutions_per_second))
        sec.set_xlabel("drum revolutions [-]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    save(fig, path)


def velocity_field(path, x, z, vx, vz, radius: float, cell: float, active=None, title: str = "") -> None:
    """Cell-averaged transverse velocity (arrows, speed in colour) with the active layer's
    particles outlined."""
    plt = pyplot()
    x, z, vx, vz = map(np.asarray, (x, z, vx, vz))
    n = int(math.ceil(2 * radius / cell))
    i = np.clip(((x + radius) / cell).astype(int), 0, n - 1)
    k = np.clip(((z + radius) / cell).astype(int), 0, n - 1)
    cnt = np.zeros((n, n))
    sx, sz = np.zeros((n, n)), np.zeros((n, n))
    np.add.at(cnt, (k, i), 1)
    np.add.at(sx, (k, i), vx)
    np.add.at(sz, (k, i), vz)
    ok = cnt >= 3
    cx = (np.arange(n) + 0.5) * cell - radius
    X, Z = np.meshgrid(cx, cx)
    U, W = np.where(ok, sx / np.maximum(cnt, 1), np.nan), np.where(ok, sz / np.maximum(cnt, 1), np.nan)
    fig, ax = plt.subplots(figsize=(6, 5))
    speed = np.hypot(U, W)
    q = ax.quiver(X[ok] * 1e3, Z[ok] * 1e3, U[ok], W[ok], speed[ok], cmap="viridis")
    fig.colorbar(q, ax=ax, label="speed [m/s]")
    if active is not None and np.any(active):
        ax.scatter(x[active] * 1e3, z[active] * 1e3, s=2, facecolors="none", edgecolors="tab:red", lw=0.3,
                   label="active layer (down-slope)")
        ax.legend(loc="upper right", fontsize=8)
    t = np.linspace(0, 2 * math.pi, 400)
    ax.plot(radius * np.cos(t) * 1e3, radius * np.sin(t) * 1e3, color="0.3", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(title)
    save(fig, path)
