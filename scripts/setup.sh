#!/usr/bin/env bash
# drummix set-up: Debian packages, a cached YADE build, our plugin library, and the
# YADE overlay prefix that the launchers in bin/ use. Idempotent: a second run with
# the same YADE key only rebuilds what changed in this clone.
#
# Environment (all optional):
#   DRUMMIX_CACHE          cache root (default ${XDG_CACHE_HOME:-$HOME/.cache}/drummix)
#   DRUMMIX_YADE_TARBALL   a local copy of yade_<ver>.orig.tar.xz (checked like a download)
#   DRUMMIX_YADE_SRC       your own YADE source tree: built into the cache with our options
#   DRUMMIX_YADE_BUILD     with DRUMMIX_YADE_SRC and DRUMMIX_YADE_PREFIX: use your own
#   DRUMMIX_YADE_PREFIX      configured build tree and install prefix as they are
#   DRUMMIX_JOBS           parallel compile jobs (default: nproc)
#   DRUMMIX_NO_APT=1       never call apt-get (fail with the list of missing packages)
#   DRUMMIX_APT_SOURCES    apt sources files to take the archive from (default: apt's own)
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
YADE_VERSION=2026.1.0
YADE_TARBALL=yade_${YADE_VERSION}.orig.tar.xz
YADE_SIZE=13548968
YADE_SHA256=c687d008298d8359bdcb7d3623dee1ab72ac20eba6777658901e555fc1223e7b
CACHE=${DRUMMIX_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/drummix}
JOBS=${DRUMMIX_JOBS:-$(nproc)}
PY=/usr/bin/python3
BUILD="$REPO/build"

# Only what the mission needs (issue 2): OpenMP, logger, GTS, VTK; no GUI.
# -save-temps is off: it only lowers compiler memory, which 24 GB does not need.
YADE_OPTIONS=(-DDISABLE_ALL=ON -DENABLE_OPENMP=ON -DENABLE_LOGGER=ON -DENABLE_GTS=ON
  -DENABLE_VTK=ON -DENABLE_GUI=OFF -DNOSUFFIX=ON -DDISABLE_SAVE_TEMPS=ON
  -DPYTHON_EXECUTABLE=$PY -DCMAKE_BUILD_TYPE=Release)

# YADE's CMake insists on IPython, numpy, matplotlib, pygraphviz, Xlib, sphinx and
# tkinter even with features off; the rest is ours (tests, analysis, VTK).
APT_PACKAGES=(cmake build-essential libboost-all-dev libeigen3-dev python3-dev
  python3-numpy python3-mpmath libbz2-dev zlib1g-dev python3-future python3-ipython
  libgts-dev libsqlite3-dev python3-pygraphviz python3-matplotlib python3-tk python3-pil
  python3-xlib python3-pickleshare python3-ipython-genutils python3-bibtexparser
  python3-git gnuplot libmpfr-dev libmpc-dev python3-sphinx libvtk9-dev
  libgtest-dev python3-pytest python3-scipy python3-vtk9 xz-utils curl ca-certificates)

say() { printf '[setup] %s\n' "$*" >&2; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

install_packages() {
  local missing=() p
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]} == 0)) && return 0
  if [[ ${DRUMMIX_NO_APT:-0} == 1 || $(id -u) != 0 ]]; then
    die "missing Debian packages: ${missing[*]} (install them as root: apt-get install ${missing[*]})"
  fi
  say "installing ${#missing[@]} Debian packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >&2 || die "apt-get update failed: is the Debian archive reachable?"
  apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 \
    || die "apt-get install failed for: ${missing[*]}"
}

check_tools() {
  local t
  for t in g++ cmake make tar; do
    command -v "$t" >/dev/null || die "required tool '$t' not found (apt-get install build-essential cmake)"
  done
  [[ -x $PY ]] || die "$PY not found: YADE is built for Debian's python3 (apt-get install python3-dev)"
}

# The Debian archive apt is configured with; the host is read, never written here.
# DRUMMIX_APT_SOURCES names other sources files to read (the tests use it).
archive_base() {
  local u files
  if [[ -n ${DRUMMIX_APT_SOURCES:-} ]]; then files=($DRUMMIX_APT_SOURCES); else files=(/etc/apt/sources.list.d/*.sources /etc/apt/sources.list); fi
  u=$( { grep -hs '^URIs:' "${files[@]}" | awk '{for(i=2;i<=NF;i++) print $i}'
         grep -hs '^deb ' "${files[@]}" | awk '{for(i=2;i<=NF;i++) if ($i ~ /^[a-z]+:\/\//) {print $i; break}}'
       } | grep -v -- '-security' | grep -E '/debian/?$' | head -n 1 || true)
  [[ -n $u ]] || die "no Debian archive found in apt's sources (${files[*]}); set DRUMMIX_YADE_TARBALL=/path/to/$YADE_TARBALL"
  echo "${u%/}"
}

verify_tarball() {  # $1 file; returns non-zero with a message on mismatch
  local f=$1 size sum
  size=$(stat -c %s "$f")
  [[ $size == "$YADE_SIZE" ]] || { say "$f: size $size, expected $YADE_SIZE"; return 1; }
  sum=$(sha256sum "$f" | cut -d' ' -f1)
  [[ $sum == "$YADE_SHA256" ]] || { say "$f: sha256 $sum, expected $YADE_SHA256"; return 1; }
}

fetch_tarball() {  # prints the path of a verified tarball
  local dl="$CACHE/downloads" f url
  if [[ -n ${DRUMMIX_YADE_TARBALL:-} ]]; then
    [[ -f $DRUMMIX_YADE_TARBALL ]] || die "DRUMMIX_YADE_TARBALL=$DRUMMIX_YADE_TARBALL: no such file"
    verify_tarball "$DRUMMIX_YADE_TARBALL" || die "DRUMMIX_YADE_TARBALL=$DRUMMIX_YADE_TARBALL is not the pinned $YADE_TARBALL"
    echo "$DRUMMIX_YADE_TARBALL"; return
  fi
  f="$dl/$YADE_TARBALL"
  if [[ -f $f ]] && verify_tarball "$f"; then echo "$f"; return; fi
  mkdir -p "$dl"
  url="$(archive_base)/pool/main/y/yade/$YADE_TARBALL"
  say "downloading $url"
  curl -fsSL --retry 2 --connect-timeout 20 -o "$f.part" "$url" \
    || die "cannot download $YADE_TARBALL from the Debian archive ($url). Without network, put the file somewhere and set DRUMMIX_YADE_TARBALL=/path/to/$YADE_TARBALL, or point DRUMMIX_YADE_SRC at a YADE $YADE_VERSION source tree."
  verify_tarball "$f.part" || { rm -f "$f.part"; die "checksum mismatch for downloaded $YADE_TARBALL (file removed); the archive copy differs from the pinned one"; }
  mv "$f.part" "$f"
  echo "$f"
}

check_user_src() {  # $1 source tree
  [[ -f $1/CMakeLists.txt && -f $1/core/Omega.hpp && -f $1/pkg/dem/ScGeom.hpp ]] \
    || die "DRUMMIX_YADE_SRC=$1 is not a YADE source tree (no CMakeLists.txt, core/Omega.hpp, pkg/dem/ScGeom.hpp)"
}

# Builds (or reuses) YADE in the cache; sets YSRC YBLD YPREFIX.
yade_from_cache() {
  local key_text key dir src tarball
  if [[ -n ${DRUMMIX_YADE_SRC:-} ]]; then
    check_user_src "$DRUMMIX_YADE_SRC"; src=$(cd "$DRUMMIX_YADE_SRC" && pwd)
    key_text="src=$src"
  else
    key_text="version=$YADE_VERSION sha256=$YADE_SHA256"
  fi
  key_text+=" options=${YADE_OPTIONS[*]} compiler=$(g++ --version | head -n 1)"
  key=$(printf '%s' "$key_text" | sha256sum | cut -c1-12)
  dir="$CACHE/yade-$YADE_VERSION-$key"
  YBLD="$dir/build"; YPREFIX="$dir/install"
  if [[ -f $dir/complete ]]; then
    YSRC=$(cat "$dir/source-dir"); say "YADE cached: $dir"; return
  fi
  mkdir -p "$dir"; printf '%s\n' "$key_text" > "$dir/key.txt"
  if [[ -z ${src:-} ]]; then
    tarball=$(fetch_tarball)
    rm -rf "$dir/src"; mkdir -p "$dir/src"
    tar -xJf "$tarball" -C "$dir/src" --strip-components=1
    src="$dir/src"
  fi
  YSRC=$src
  say "building YADE $YADE_VERSION in $dir with $JOBS jobs (about 45 min on 2 cores)"
  local t0=$SECONDS
  mkdir -p "$YBLD"
  ( cd "$YBLD" && cmake "$YSRC" -DCMAKE_INSTALL_PREFIX="$YPREFIX" "${YADE_OPTIONS[@]}" ) > "$dir/configure.log" 2>&1 \
    || die "YADE configure failed, see $dir/configure.log"
  make -C "$YBLD" -j"$JOBS" > "$dir/build.log" 2>&1 || die "YADE build failed, see $dir/build.log"
  make -C "$YBLD" install > "$dir/install.log" 2>&1 || die "YADE install failed, see $dir/install.log"
  # Object files are not needed to build plugins against this YADE: drop 4 GB of them.
  find "$YBLD" -name '*.o' -delete
  echo "$YSRC" > "$dir/source-dir"
  echo "$((SECONDS - t0))" > "$dir/build-seconds"
  touch "$dir/complete"
  say "YADE built in $((SECONDS - t0)) s"
}

yade_from_user() {
  YSRC=$DRUMMIX_YADE_SRC YBLD=$DRUMMIX_YADE_BUILD YPREFIX=$DRUMMIX_YADE_PREFIX
  check_user_src "$YSRC"
  [[ -f $YBLD/CMakeCache.txt && -f $YBLD/CMakeFiles/pkg_common.dir/flags.make ]] \
    || die "DRUMMIX_YADE_BUILD=$YBLD is not a configured YADE build tree (no CMakeCache.txt or CMakeFiles/pkg_common.dir/flags.make)"
  [[ -x $YPREFIX/bin/yade ]] || die "DRUMMIX_YADE_PREFIX=$YPREFIX has no bin/yade (run 'make install' in your build tree)"
}

main() {
  # Checked before anything is installed or built (CMake would only see it after YADE's build).
  case ${DRUMMIX_AVX2:-AUTO} in
    [Aa][Uu][Tt][Oo] | [Oo][Nn] | [Oo][Ff][Ff]) ;;
    *) die "DRUMMIX_AVX2='${DRUMMIX_AVX2}' (allowed: auto, on, off)" ;;
  esac
  install_packages
  check_tools
  if [[ -n ${DRUMMIX_YADE_BUILD:-}${DRUMMIX_YADE_PREFIX:-} ]]; then
    [[ -n ${DRUMMIX_YADE_SRC:-} && -n ${DRUMMIX_YADE_BUILD:-} && -n ${DRUMMIX_YADE_PREFIX:-} ]] \
      || die "DRUMMIX_YADE_SRC, DRUMMIX_YADE_BUILD and DRUMMIX_YADE_PREFIX go together (got SRC='${DRUMMIX_YADE_SRC:-}', BUILD='${DRUMMIX_YADE_BUILD:-}', PREFIX='${DRUMMIX_YADE_PREFIX:-}')"
    yade_from_user
  else
    yade_from_cache
  fi
  [[ ${1:-} == --yade-only ]] && return 0
  say "building drummix plugins in $BUILD"
  mkdir -p "$BUILD"
  cmake -S "$REPO" -B "$BUILD" -DYADE_SOURCE_DIR="$YSRC" -DYADE_BUILD_DIR="$YBLD" \
    -DYADE_PREFIX="$YPREFIX" -DCMAKE_BUILD_TYPE=Release -DDRUMMIX_AVX2="${DRUMMIX_AVX2:-AUTO}" > "$BUILD/configure.log" 2>&1 \
    || { cat "$BUILD/configure.log" >&2; die "drummix configure failed"; }
  cmake --build "$BUILD" -j"$JOBS" >&2 || die "drummix build failed"
  cmake --install "$BUILD" > /dev/null || die "drummix overlay install failed"
  say "ready: $REPO/bin/yade"
}

main "$@"
