#!/usr/bin/env bash
# The README's first command: set up, build, and run the dam break (on the GPU when there is one,
# else on the CPU backend). Results go to out/dam_break (replaced on each run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
bash jobs/build.sh
./build/sph run configs/dam_break.toml --out out/dam_break --overwrite "$@"
