"""scripts/setup.sh: the cache key is reused, and bad environments get clear errors (each of
these stops before any build starts, so the tests take seconds)."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SETUP = REPO / "scripts" / "setup.sh"


def run_setup(tmp_path, *args, path=None, **env):
    e = dict(os.environ, DRUMMIX_NO_APT="1", DRUMMIX_CACHE=str(tmp_path / "cache"), **env)
    if path is not None:
        e["PATH"] = path
    return subprocess.run(["bash", str(SETUP), "--yade-only", *args], capture_output=True, text=True, env=e,
                          timeout=120, stdin=subprocess.DEVNULL)


def test_second_run_reuses_the_cached_yade():
    """The default cache already holds this key's build (the suite runs after set-up)."""
    r = subprocess.run(["bash", str(SETUP), "--yade-only"], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, DRUMMIX_NO_APT="1"))
    assert r.returncode == 0, r.stderr
    assert "YADE cached" in r.stderr and "building YADE" not in r.stderr


def test_tarball_with_wrong_checksum_is_refused(tmp_path):
    bad = tmp_path / "yade_2026.1.0.orig.tar.xz"
    bad.write_bytes(b"x" * 13548968)
    r = run_setup(tmp_path, DRUMMIX_YADE_TARBALL=str(bad))
    assert r.returncode != 0
    assert "sha256" in r.stderr and "is not the pinned yade_2026.1.0.orig.tar.xz" in r.stderr


def test_download_with_wrong_checksum_is_refused_and_removed(tmp_path):
    mirror = tmp_path / "mirror" / "debian"
    f = mirror / "pool/main/y/yade/yade_2026.1.0.orig.tar.xz"
    f.parent.mkdir(parents=True)
    f.write_bytes(b"not yade")
    src = tmp_path / "test.sources"
    src.write_text(f"Types: deb\nURIs: file://{mirror}\nSuites: bookworm\nComponents: main\n")
    r = run_setup(tmp_path, DRUMMIX_APT_SOURCES=str(src))
    assert r.returncode != 0
    assert "checksum mismatch" in r.stderr
    assert not list((tmp_path / "cache" / "downloads").glob("*"))  # nothing half-downloaded is kept


def test_unreachable_archive_names_file_and_alternative(tmp_path):
    src = tmp_path / "test.sources"
    src.write_text("Types: deb\nURIs: http://127.0.0.1:9/debian\nSuites: bookworm\nComponents: main\n")
    r = run_setup(tmp_path, DRUMMIX_APT_SOURCES=str(src))
    assert r.returncode != 0
    assert "cannot download yade_2026.1.0.orig.tar.xz" in r.stderr
    assert "DRUMMIX_YADE_TARBALL" in r.stderr and "DRUMMIX_YADE_SRC" in r.stderr


def test_missing_compiler_is_named(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ["bash", "dpkg-query", "grep", "id", "dirname", "nproc", "cmake", "make", "tar", "head", "cut", "sha256sum"]:
        p = shutil.which(tool)
        if p:
            (bin_dir / tool).symlink_to(p)
    r = run_setup(tmp_path, path=str(bin_dir))
    assert r.returncode != 0
    assert "required tool 'g++' not found" in r.stderr


def test_unusable_user_trees_are_refused(tmp_path):
    empty = tmp_path / "notyade"
    empty.mkdir()
    r = run_setup(tmp_path, DRUMMIX_YADE_SRC=str(empty))
    assert r.returncode != 0 and f"DRUMMIX_YADE_SRC={empty} is not a YADE source tree" in r.stderr
    r = run_setup(tmp_path, DRUMMIX_YADE_BUILD=str(empty))
    assert r.returncode != 0 and "go together" in r.stderr
    fake_src = tmp_path / "src"
    for rel in ["CMakeLists.txt", "core/Omega.hpp", "pkg/dem/ScGeom.hpp"]:
        (fake_src / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake_src / rel).write_text("")
    r = run_setup(tmp_path, DRUMMIX_YADE_SRC=str(fake_src), DRUMMIX_YADE_BUILD=str(empty), DRUMMIX_YADE_PREFIX=str(empty))
    assert r.returncode != 0 and f"DRUMMIX_YADE_BUILD={empty} is not a configured YADE build tree" in r.stderr


def test_bad_avx2_setting_stops_before_anything_is_installed(tmp_path):
    r = run_setup(tmp_path, DRUMMIX_AVX2="maybe")
    assert r.returncode != 0
    assert "DRUMMIX_AVX2='maybe' (allowed: auto, on, off)" in r.stderr
    assert not (tmp_path / "cache").exists()  # checked before the cache is touched


def configure_kernels_only(tmp_path, *options):
    """CMake without YADE (only the kernels and their tests): seconds."""
    return subprocess.run(["cmake", "-S", str(REPO), "-B", str(tmp_path / "b"), *options],
                          capture_output=True, text=True, timeout=120)


def cache_value(build: Path, name: str) -> str:
    line = next(x for x in (build / "CMakeCache.txt").read_text().splitlines() if x.startswith(name + ":"))
    return line.split("=", 1)[1]


def machine_has_avx2() -> bool:
    flags = next(x for x in Path("/proc/cpuinfo").read_text().splitlines() if x.startswith("flags"))
    return "avx2" in flags.split()


@pytest.mark.parametrize("setting, expected", [("AUTO", None), ("auto", None), ("ON", "ON"), ("off", "OFF")])
def test_avx2_setting_resolves(tmp_path, setting, expected):
    r = configure_kernels_only(tmp_path, f"-DDRUMMIX_AVX2={setting}")
    assert r.returncode == 0, r.stderr
    want = expected or ("ON" if machine_has_avx2() else "OFF")
    assert cache_value(tmp_path / "b", "DRUMMIX_AVX2_ENABLED") == want
    assert f"drummix plugin for AVX2: {want}" in r.stdout


def test_bad_avx2_setting_is_refused_by_cmake(tmp_path):
    r = configure_kernels_only(tmp_path, "-DDRUMMIX_AVX2=maybe")
    assert r.returncode != 0
    assert "DRUMMIX_AVX2=maybe (allowed: AUTO, ON, OFF)" in r.stderr


def test_plugin_is_built_as_its_avx2_setting_says_and_never_contracts():
    """The built plugin holds VEX arithmetic exactly when AVX2 was resolved on, and no fused
    multiply-add either way (contraction would change roundings against YADE's own build; the
    bit-for-bit trajectory tests of the optimised path check the rest)."""
    build = REPO / "build"
    enabled = cache_value(build, "DRUMMIX_AVX2_ENABLED") == "ON"
    if cache_value(build, "DRUMMIX_AVX2").upper() == "AUTO":
        assert enabled == machine_has_avx2()
    asm = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(build / "libdrummix.so")],
                         capture_output=True, text=True, check=True).stdout
    mnemonics = [line.split("\t")[1].split()[0] for line in asm.splitlines() if line.count("\t") >= 1 and ":\t" in line]
    vex = sum(1 for m in mnemonics if m in ("vmulsd", "vaddsd", "vsubsd", "vdivsd", "vmulpd", "vaddpd"))
    fma = sum(1 for m in mnemonics if m.startswith(("vfmadd", "vfmsub", "vfnmadd", "vfnmsub")))
    assert fma == 0
    assert (vex > 100) == enabled, f"{vex} VEX arithmetic instructions with DRUMMIX_AVX2_ENABLED={enabled}"
