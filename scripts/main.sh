#!/usr/bin/env bash
# The main job: set-up (idempotent), then the paper-preset drum run (high cohesion, 4 baffles
# of L_b/R = 0.5, 12 s of rotation) into out/main. Extra arguments go to run_drum.py
# (bin/yade -n -x scripts/run_drum.py --help lists them); DRUMMIX_THREADS sets the thread count.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
for a in "$@"; do
  [[ $a == -h || $a == --help ]] && exec bin/drummix run --help # no set-up needed to read the options
done
bash scripts/setup.sh
# OpenMP threads: all cores unless DRUMMIX_THREADS says otherwise.
exec bin/yade -n -j "${DRUMMIX_THREADS:-$(nproc)}" -x scripts/run_drum.py "$@"
