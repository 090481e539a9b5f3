#!/usr/bin/env bash
# ParaView's three XDMF readers (legacy XDMFReader, Xdmf3ReaderS, Xdmf3ReaderT) open the
# series.xdmf of a dam break whole: both blocks, every time step, the point arrays
# (open_series.py). Skips (exit 77) where pvpython or xvfb-run is not installed: ParaView is
# optional (apt-get install --no-install-recommends paraview python3-paraview xvfb xauth).
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
if ! command -v pvpython >/dev/null || ! command -v xvfb-run >/dev/null; then
  echo "SKIP: pvpython or xvfb-run not installed"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out="$tmp/run"
"$exe" run "$src/configs/dam_break.toml" --out "$out" --backend cpu -q \
  --set particles.spacing=0.05 --set time.end=0.06 --set output.interval=0.02 || exit 1
attr() { h5dump -m %.17g -a "$2" "$out/$1" | sed -n 's/^ *(0): *//p' | head -1; }
steps=$(ls "$out"/step_*.h5 | wc -l)
n_fluid=$(attr step_000000.h5 particles)  # no emitters: the same in every step
n_boundary=$(attr boundary.h5 particles)
times=$(for f in "$out"/step_*.h5; do attr "$(basename "$f")" time; done | paste -sd,)
[ "$steps" -ge 4 ] || { echo "FAIL: $steps step files"; exit 1; }
echo "run: $steps steps, $n_fluid fluid, $n_boundary boundary particles, times $times"
# pvpython renders only through X; reading needs no display, but some builds want one anyway.
xvfb-run -a pvpython "$src/tests/paraview/open_series.py" "$out/series.xdmf" "$steps" \
  "$n_fluid" "$n_boundary" "$times" 2>&1 | grep -v '^$'
exit "${PIPESTATUS[0]}"
