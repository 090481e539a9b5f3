#!/usr/bin/env bash
# One HDF5 file per output step whatever the rank count: a run on NP ranks (collective MPI-IO
# writes with parallel HDF5, rank 0 gathering with serial HDF5) writes the same datasets as the
# one-rank run, ordered by id, and the XDMF series lists the same steps.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; np=${NP:?}; mpiexec=${MPIEXEC:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
args=(run "$src/configs/dam_break.toml" --backend cpu --set particles.spacing=0.05
      --set output.interval=0.01 --max-steps 40 --overwrite -q)
"$exe" "${args[@]}" --out "$tmp/one" || { echo "FAIL: 1-rank run"; exit 1; }
"$mpiexec" -np "$np" "$exe" "${args[@]}" --out "$tmp/many" || { echo "FAIL: $np-rank run"; exit 1; }
fail=0
for f in "$tmp"/one/step_*.h5; do
  g="$tmp/many/$(basename "$f")"
  [ -f "$g" ] || { echo "FAIL: $(basename "$f") missing at $np ranks"; fail=1; continue; }
  for d in position velocity density pressure id connectivity; do
    h5diff -q "$f" "$g" "/$d" "/$d" || { echo "FAIL: $(basename "$f") /$d differs"; fail=1; }
  done
done
a=$(grep -c '<Time ' "$tmp/one/series.xdmf"); b=$(grep -c '<Time ' "$tmp/many/series.xdmf")
[ "$a" = "$b" ] || { echo "FAIL: XDMF lists $a steps at 1 rank, $b at $np"; fail=1; }
ls "$tmp"/many/*.tmp >/dev/null 2>&1 && { echo "FAIL: temporary files left"; fail=1; }
[ $fail -eq 0 ] && echo "ok: $a steps identical at 1 and $np ranks"
exit $fail
