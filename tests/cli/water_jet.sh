#!/usr/bin/env bash
# Open scenes at the command line (configs/water_jet.toml at a coarse spacing, with a second
# nozzle just inside the domain's +x face whose particles leave the domain after ~50 steps):
#  (1) the run reports emitted and removed particles (progress line, diagnostics.json, probes.csv);
#  (2) restart in the middle of filling (after particles were removed) is bitwise the
#      uninterrupted run, at 1 rank, 2 -> 1 and 1 -> 3 ranks; 2 ranks write the same step files
#      as 1 (collective rows by id, with gaps in the ids);
#  (3) an open-top splash leaving the domain: exit 3 naming domain.outflow and the face without
#      outflow; with domain.outflow = "remove" the run completes and counts what left.
set -u
exe=${SPH_EXE:?}; src=${SPH_SOURCE_DIR:?}; mpiexec=${MPIEXEC:-mpirun}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
scene="$src/configs/water_jet.toml"
base=(--backend cpu --set particles.spacing=0.025 --set output.interval=0.004
        --set 'emitter[1].position=[0.58,0.25,0.9]' --set 'emitter[1].direction=[1,0,0]'
        --set emitter[1].radius=0.02 --set emitter[1].speed=2
        --set probes.density=true)
common=("${base[@]}" -q)
same() {  # file a, file b, what
  local d
  for d in position velocity density pressure id; do
    h5diff -q "$1" "$2" "/$d" "/$d" >/dev/null || { bad "$3: /$d differs ($1 vs $2)"; return; }
  done
  echo "ok   $3"
}
json() {  # file, key: the value of "key" in the "end" object
  sed -n 's/.*"end": {\(.*\)}.*/\1/p' "$1" | tr ',' '\n' | sed -n "s/.*\"$2\": \([0-9.e+-]*\).*/\1/p"
}

# (1) counts in the output
out=$("$exe" run "$scene" "${base[@]}" --out "$tmp/ref" --max-steps 120 2>&1) || bad "reference run: $out"
grep -q "particles = .* (removed [0-9]*)" <<<"$out" || bad "progress line without the removed count"
rem=$(json "$tmp/ref/diagnostics.json" removed); emi=$(json "$tmp/ref/diagnostics.json" emitted)
[ -n "$rem" ] && [ "$rem" -gt 0 ] || bad "diagnostics.json: removed = '$rem', expected > 0"
[ -n "$emi" ] && [ "$emi" -gt "$rem" ] || bad "diagnostics.json: emitted = '$emi'"
fluid=$(json "$tmp/ref/diagnostics.json" fluid)
[ "$fluid" = "$((emi - rem))" ] || bad "diagnostics: fluid $fluid != emitted $emi - removed $rem"
hdr=$(grep '^step,' "$tmp/ref/probes.csv")
grep -q 'fluid \[1\],emitted \[1\],removed \[1\]' <<<"$hdr" || bad "probes.csv header lacks the counts: $hdr"
last=$(tail -1 "$tmp/ref/probes.csv" | awk -F, '{print $(NF-2)","$(NF-1)","$NF}')
[ "$last" = "$fluid,$emi,$rem" ] || bad "probes.csv last row counts '$last', diagnostics $fluid,$emi,$rem"
echo "ok   counts: $emi emitted, $rem removed, $fluid fluid (progress line, diagnostics, probes)"
ref="$tmp/ref/step_000120.h5"

# (2) restarts in the middle of filling, bitwise
ck=(--set checkpoint.interval_steps=70)
"$exe" run "$scene" "${common[@]}" --out "$tmp/a" --max-steps 70 "${ck[@]}" || bad "first half"
ca=$(h5dump -a /removed "$tmp/a/checkpoint_00000070.h5" 2>/dev/null | sed -n 's/.*(0): \([0-9]*\).*/\1/p')
[ -n "$ca" ] && [ "$ca" -gt 0 ] || bad "the checkpoint at step 70 records removed = '$ca', expected > 0"
"$exe" run "$scene" "${common[@]}" --out "$tmp/a" --max-steps 120 "${ck[@]}" --restart latest \
  || bad "restart at 1 rank"
same "$ref" "$tmp/a/step_000120.h5" "restart mid-fill at 1 rank == uninterrupted"
"$mpiexec" -np 2 "$exe" run "$scene" "${common[@]}" --out "$tmp/b" --max-steps 70 "${ck[@]}" \
  || bad "first half at 2 ranks"
same "$tmp/a/step_000070.h5" "$tmp/b/step_000070.h5" "2 ranks write the 1-rank step file (gaps in the ids)"
"$exe" run "$scene" "${common[@]}" --out "$tmp/b" --max-steps 120 "${ck[@]}" --restart latest \
  || bad "restart of a 2-rank checkpoint at 1 rank"
same "$ref" "$tmp/b/step_000120.h5" "restart mid-fill 2 -> 1 rank == uninterrupted"
"$exe" run "$scene" "${common[@]}" --out "$tmp/c" --max-steps 70 "${ck[@]}" || bad "first half (c)"
"$mpiexec" -np 3 "$exe" run "$scene" "${common[@]}" --out "$tmp/c" --max-steps 120 "${ck[@]}" \
  --restart latest || bad "restart of a 1-rank checkpoint at 3 ranks"
same "$ref" "$tmp/c/step_000120.h5" "restart mid-fill 1 -> 3 ranks == uninterrupted"

# (3) an open-top splash: water thrown up out of the domain
splash=(--backend cpu --set particles.spacing=0.05 --set container.open_top=true
        --set 'fluid[0].velocity=[0,0,3]' --set time.end=0.25 --set output.interval=0)
msg=$("$exe" run "$src/configs/dam_break.toml" "${splash[@]}" -q --out "$tmp/s1" 2>&1); rc=$?
[ $rc -eq 3 ] || bad "splash without outflow: exit $rc, expected 3"
grep -q 'domain.outflow = "remove"' <<<"$msg" || bad "the exit-3 message does not name domain.outflow: $msg"
grep -q 'through the z = max face' <<<"$msg" || bad "the exit-3 message does not say where: $msg"
msg=$("$exe" run "$src/configs/dam_break.toml" "${splash[@]}" --set 'domain.outflow="remove"' \
  --out "$tmp/s2" 2>&1); rc=$?
[ $rc -eq 0 ] || bad "splash with outflow: exit $rc, expected 0: $(tail -3 <<<"$msg")"
rem=$(json "$tmp/s2/diagnostics.json" removed)
[ -n "$rem" ] && [ "$rem" -gt 0 ] || bad "splash with outflow: removed = '$rem'"
grep -q '"outcome": "completed"' "$tmp/s2/diagnostics.json" || bad "splash with outflow: not completed"
grep -q "fluid particles removed" <<<"$msg" || bad "splash with outflow: the summary does not say how many left"
echo "ok   splash: exit 3 naming domain.outflow without it; with it completed, $rem removed"

[ $fail -eq 0 ] && echo "ok: open scenes report their counts and restart bitwise; outflow removes and counts"
exit $fail
