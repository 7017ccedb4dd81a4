#!/usr/bin/env bash
# The test command: set-up (idempotent), then the C++ unit tests (CTest) and the Python
# tests (pytest, which drive YADE through bin/yade -n -x). Exits non-zero on any failure.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
bash scripts/setup.sh
# Test-only Debian packages: a one-node SLURM for the cluster backend's test, LIGGGHTS for the
# cross-code module's, valgrind for the instruction counts' (each skips, saying so, where they
# cannot be installed).
TEST_PACKAGES=(slurmctld slurmd slurm-client munge liggghts valgrind)
missing=()
for p in "${TEST_PACKAGES[@]}"; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p"); done
if ((${#missing[@]})); then
  if [[ $(id -u) == 0 ]]; then
    echo "== installing test packages: ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 \
      || echo "could not install ${missing[*]}: the tests that need them will be skipped" >&2
  else
    echo "not root: ${missing[*]} not installed, the tests that need them will be skipped" >&2
  fi
fi
echo "== C++ unit tests (ctest)"
ctest --test-dir build --output-on-failure
echo "== Python tests (pytest)"
set +e
/usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python "$@"
rc=$?
set -e
# pytest's 5 means no test was collected: that is a failure of this suite, not a pass.
if ((rc == 5)); then echo "pytest collected no tests" >&2; exit 1; fi
exit $rc
