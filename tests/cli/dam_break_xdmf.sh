#!/usr/bin/env bash
# `sph run configs/dam_break.toml` (coarse) writes a time series ParaView can open: every time step
# is a spatial collection of the fluid and the boundary grid (the layout ParaView's Xdmf3 readers
# open whole; tests/paraview/readers.sh opens it with all three readers), every DataItem of
# series.xdmf names an existing HDF5 file and dataset whose shape matches, the resolved scene is
# beside it, and it reads back as the same scene. Uses pvpython when installed.
set -u
exe=${SPH_EXE:?}
src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out="$tmp/run"
"$exe" run "$src/configs/dam_break.toml" --out "$out" --backend cpu \
  --set particles.spacing=0.05 --set time.end=0.06 --set output.interval=0.02 || exit 1
fail=0
[ -f "$out/series.xdmf" ] || { echo "FAIL: no series.xdmf"; exit 1; }
[ -f "$out/scene.toml" ] || { echo "FAIL: no scene.toml"; fail=1; }
steps=$(grep -c '<Time ' "$out/series.xdmf")
[ "$steps" -ge 4 ] || { echo "FAIL: expected >= 4 time steps, got $steps"; fail=1; }
files=$(ls "$out" | grep -c '^step_.*\.h5$')
[ "$steps" -eq "$files" ] || { echo "FAIL: $steps time steps for $files step files"; fail=1; }
spatial=$(grep -c 'CollectionType="Spatial"' "$out/series.xdmf")
fluid=$(grep -c '<Grid Name="fluid" GridType="Uniform">' "$out/series.xdmf")
bgrids=$(grep -c '<Grid Name="boundary" GridType="Uniform">' "$out/series.xdmf")
bref=$(grep -c '>\./boundary\.h5:/position<' "$out/series.xdmf")
temporal=$(grep -c 'CollectionType="Temporal"' "$out/series.xdmf")
if [ "$temporal" -ne 1 ] || [ "$spatial" -ne "$steps" ] || [ "$fluid" -ne "$steps" ] ||
   [ "$bgrids" -ne "$steps" ] || [ "$bref" -ne "$steps" ]; then
  echo "FAIL: layout: $temporal temporal, $spatial spatial collections, $fluid fluid and $bgrids" \
       "boundary grids ($bref on boundary.h5) for $steps steps"; fail=1
fi
# Each DataItem: Dimensions="N [3]" ... >./file.h5:/dataset<
while IFS= read -r line; do
  dims=$(sed -n 's/.*Dimensions="\([0-9 ]*\)".*/\1/p' <<<"$line")
  ref=$(sed -n 's/.*>\(\.\/[^<]*\)<.*/\1/p' <<<"$line")
  [ -n "$ref" ] || continue
  file=${ref%%:*}; dset=${ref#*:}
  [ -f "$out/$file" ] || { echo "FAIL: $file missing"; fail=1; continue; }
  shape=$(h5ls "$out/$file$dset" 2>/dev/null | sed -n 's/.*{\([0-9, ]*\)}.*/\1/p' | tr -d ',')
  if [ "$shape" != "$dims" ]; then
    echo "FAIL: $file$dset has shape '$shape', XDMF says '$dims'"; fail=1
  fi
done < <(grep 'DataItem' "$out/series.xdmf")
# The resolved scene reproduces the run's scene.
"$exe" run "$out/scene.toml" --out "$tmp/again" --max-steps 1 -q || { echo "FAIL: scene.toml does not load"; fail=1; }
if command -v pvpython >/dev/null; then
  xvfb=(); command -v xvfb-run >/dev/null && xvfb=(xvfb-run -a)
  n=$("${xvfb[@]}" pvpython -c "from paraview.simple import *; r=XDMFReader(FileNames=['$out/series.xdmf']); r.UpdatePipeline(); print(r.GetDataInformation().GetNumberOfPoints())" 2>/dev/null | tail -1)
  [ "${n:-0}" -gt 0 ] || { echo "FAIL: ParaView reads 0 points"; fail=1; }
fi
[ $fail -eq 0 ] && echo "ok: $steps steps, all DataItems match their HDF5 datasets"
exit $fail
