#!/usr/bin/env bash
# Issue 17 (reliability, round two) at the command line; each case failed before the fix:
#   large_scene_checkpoint  a scene whose resolved text is over 64 KiB checkpoints and restarts
#   overwrite_user_file     --overwrite --out . never replaces the user's own scene.toml
#   sigint                  Ctrl-C (SIGINT) checkpoints, writes diagnostics and exits 0
#   sigusr1_startup         SIGUSR1 during start-up (Slurm's --signal) stops at the first step
#   scene_name              "../../x", "" and a newline are refused (exit 2, nothing written)
#   fluid_in_wall/obstacle  validation errors naming the boxes
#   limits                  a 17 MiB scene file, 5,000 [[fluid]] boxes: exit 2 with the limit
#   h_factor                0 neighbours: exit 2 naming sph.h_factor and the number
#   exit_codes              every usage error exits 2 (run, bench, a bare sph); the "no usable
#                           GPU" notice goes to stderr
#   mpi_one_message         (with MPIEXEC) one bad-key message under mpirun -np 2, not one per rank
#   dt_underflow            a time step that cannot advance time: exit 3 naming time.dt_max
#   splash_exit             a particle leaving the domain: exit 3 naming the face and domain.max
#   restart_hint            the printed "continue with" command works with --set overrides, and
#                           the restarted run's summary and diagnostics count from step 0
set -u
exe=$(readlink -f "${SPH_EXE:?}"); src=${SPH_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
base="$src/configs/dam_break.toml"
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
small=(--backend cpu --set particles.spacing=0.05 -q)

# expect2 NAME FRAGMENT ARGS...: sph ARGS exits 2 and prints FRAGMENT.
expect2() {
  local name=$1 frag=$2; shift 2
  local out code
  out=$("$exe" "$@" 2>&1); code=$?
  if [ $code -ne 2 ]; then bad "$name: exit $code, expected 2: $(head -3 <<<"$out")"; return 1; fi
  if ! grep -qF -- "$frag" <<<"$out"; then bad "$name: message lacks '$frag': $(head -3 <<<"$out")"; return 1; fi
  ok "$name (exit 2): $(grep -m1 -F -- "$frag" <<<"$out" | cut -c1-160)"
}

# ---- large_scene_checkpoint: 700 probes make the resolved text ~150 KiB ----------------------
big="$tmp/big.toml"
cp "$base" "$big"
for i in $(seq 0 699); do
  printf '[[probe]]\nname = "p%d"\nposition = [0.2, 0.3, 0.1]\nquantity = "pressure"\n' "$i" >>"$big"
done
d="$tmp/big_out"
"$exe" run "$big" --out "$d" "${small[@]}" --set output.interval=0 --set checkpoint.interval_steps=2 \
  --max-steps 4 >"$tmp/big.log" 2>&1; code=$?
sz=$(stat -c %s "$d/scene.toml" 2>/dev/null || echo 0)
if [ $code -ne 0 ] || [ ! -f "$d/checkpoint_00000004.h5" ] || [ ! -f "$d/diagnostics.json" ]; then
  bad "large_scene_checkpoint: exit $code, scene.toml $sz bytes: $(tail -3 "$tmp/big.log")"
elif [ "$sz" -le 65536 ]; then
  bad "large_scene_checkpoint: the resolved scene is only $sz bytes (the case needs > 64 KiB)"
else
  "$exe" run "$big" --out "$d" "${small[@]}" --set output.interval=0 --set checkpoint.interval_steps=2 \
    --max-steps 6 --restart latest >"$tmp/big2.log" 2>&1 && [ -f "$d/checkpoint_00000006.h5" ] \
    && ok "large_scene_checkpoint: $sz-byte scene checkpointed at steps 2, 4 and restarted to 6" \
    || bad "large_scene_checkpoint: restart failed: $(tail -3 "$tmp/big2.log")"
fi

# ---- overwrite_user_file: the user's scene.toml in --out . -------------------------------------
w="$tmp/work"; mkdir -p "$w"
sed 's/^spacing = 0.02 .*/spacing = 0.05/' "$base" >"$w/scene.toml"
echo "my notes" >"$w/notes.txt"
before=$(md5sum "$w/scene.toml")
out=$(cd "$w" && "$exe" run scene.toml --out . --overwrite --backend cpu --max-steps 2 -q 2>&1); code=$?
if [ $code -ne 2 ] || [ "$(md5sum "$w/scene.toml")" != "$before" ] || ! grep -q "scene.toml" <<<"$out" \
   || [ -e "$w/step_000000.h5" ]; then
  bad "overwrite_user_file: exit $code, scene.toml changed or output written: $out"
else
  ok "overwrite_user_file (exit 2, scene.toml untouched): $(head -1 <<<"$out" | cut -c1-160)"
fi
# Our own results are still replaced, and other files are left alone.
o="$tmp/own"; mkdir -p "$o"; echo keep >"$o/notes.txt"
"$exe" run "$base" --out "$o" --overwrite "${small[@]}" --max-steps 2 >/dev/null 2>&1 &&
  "$exe" run "$base" --out "$o" --overwrite "${small[@]}" --max-steps 3 >/dev/null 2>&1 &&
  grep -q "max_steps = 3" "$o/scene.toml" && [ "$(cat "$o/notes.txt")" = keep ] \
  && ok "overwrite_own_results: a second --overwrite run replaced ours, kept notes.txt" \
  || bad "overwrite_own_results: --overwrite over our own output failed"
# A user's file of one of our names put into a folder a run prepared: refused if not ours.
echo "precious" >"$o/probes.csv"
"$exe" run "$base" --out "$o" --overwrite "${small[@]}" --max-steps 2 >/dev/null 2>&1; code=$?
[ $code -eq 2 ] && [ "$(cat "$o/probes.csv")" = precious ] \
  && ok "overwrite_foreign_probes_csv (exit 2, kept)" || bad "overwrite_foreign_probes_csv: exit $code"

# ---- sigint ------------------------------------------------------------------------------------
s="$tmp/sigint"
"$exe" run "$base" --out "$s" "${small[@]}" --set time.end=1000 --set output.interval=0 \
  >"$tmp/sigint.log" 2>&1 &
pid=$!
for _ in $(seq 1 100); do [ -f "$s/step_000000.h5" ] && break; sleep 0.1; done
sleep 0.5
kill -INT "$pid"
for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
kill -0 "$pid" 2>/dev/null && { kill -KILL "$pid"; bad "sigint: still running 10 s after SIGINT"; }
wait "$pid"; code=$?
if [ $code -eq 0 ] && ls "$s"/checkpoint_*.h5 >/dev/null 2>&1 && grep -q '"outcome": "stopped"' "$s/diagnostics.json" 2>/dev/null; then
  ok "sigint: exit 0, $(basename "$(ls "$s"/checkpoint_*.h5 | tail -1)"), diagnostics outcome stopped"
else
  bad "sigint: exit $code, files: $(ls "$s" 2>/dev/null | tr '\n' ' ')"
fi

# ---- sigusr1_startup ---------------------------------------------------------------------------
# Slurm's --signal can come seconds into a segment, while sph is still starting (MPI, the scene,
# a restart's read): the signal is kept and the run stops at its first step (exit 0, stopped),
# instead of SIGUSR1's default action killing it. A fine spacing keeps the start-up long.
u="$tmp/usr1"
"$exe" run "$base" --out "$u" --backend cpu --set particles.spacing=0.008 --set output.interval=0 \
  --set time.end=1000 >"$tmp/usr1.log" 2>&1 &
pid=$!
sleep 0.2
kill -USR1 "$pid"
for _ in $(seq 1 1200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
kill -0 "$pid" 2>/dev/null && { kill -KILL "$pid"; bad "sigusr1_startup: still running 120 s after SIGUSR1"; }
wait "$pid"; code=$?
started=$(grep -c "^step " "$tmp/usr1.log")
if [ $code -eq 0 ] && grep -q '"outcome": "stopped"' "$u/diagnostics.json" 2>/dev/null &&
   grep -q "received SIGUSR1" "$u/diagnostics.json"; then
  ok "sigusr1_startup: exit 0, diagnostics outcome stopped by SIGUSR1 ($started progress lines)"
else
  bad "sigusr1_startup: exit $code (138 = killed by SIGUSR1): $(tail -3 "$tmp/usr1.log")"
fi

# ---- scene_name --------------------------------------------------------------------------------
mkdir -p "$tmp/a/b"
out=$(cd "$tmp/a/b" && "$exe" run "$base" --set 'scene.name="../../x"' --max-steps 1 -q 2>&1); code=$?
if [ $code -eq 2 ] && grep -q "scene.name" <<<"$out" && [ ! -e "$tmp/x" ] && [ ! -e "$tmp/a/x" ] && [ ! -e "$tmp/a/b/out" ]; then
  ok "scene_name ../../x (exit 2, nothing written): $(head -1 <<<"$out" | cut -c1-160)"
else
  bad "scene_name ../../x: exit $code: $out"
fi
expect2 scene_name_empty "scene.name" run "$base" --set 'scene.name=""' --out "$tmp/n1"
expect2 scene_name_newline "scene.name" run "$base" --set 'scene.name="a\nb"' --out "$tmp/n2"

# ---- fluid in walls or obstacles -----------------------------------------------------------------
expect2 fluid_in_wall "fluid[0].min" run "$base" --set 'fluid[0].min=[-0.04, 0, 0]' --out "$tmp/f1"
expect2 fluid_in_obstacle "obstacle[0]" run "$base" --set 'obstacle[0].min=[-0.01, -0.01, -0.01]' \
  --set 'obstacle[0].max=[0.45, 0.61, 0.85]' --out "$tmp/f2"

# ---- limits --------------------------------------------------------------------------------------
{ cat "$base"; head -c $((17 * 1024 * 1024)) /dev/zero | tr '\0' '\n'; } >"$tmp/huge.toml"
expect2 limit_file_size "16 MiB" run "$tmp/huge.toml" --out "$tmp/l1"
cp "$base" "$tmp/boxes.toml"
for i in $(seq 1 5000); do printf '[[fluid]]\nmin = [1.0, 0.1, 0.1]\nmax = [1.1, 0.2, 0.2]\n'; done >>"$tmp/boxes.toml"
expect2 limit_fluid_boxes "limit of 4096" run "$tmp/boxes.toml" --out "$tmp/l2"

# ---- h_factor ------------------------------------------------------------------------------------
expect2 h_factor_no_neighbours "0 neighbour(s)" run "$base" --set sph.h_factor=0.5 --out "$tmp/h1"

# ---- exit codes ----------------------------------------------------------------------------------
expect2 exit_unknown_option "--bogus" run "$base" --bogus
expect2 exit_missing_scene "scene" run
expect2 exit_bad_backend "--backend" run "$base" --backend quantum
expect2 exit_bare_sph "Subcommands"
expect2 exit_unknown_subcommand "subcommand" frobnicate
expect2 exit_bench_bad_sizes "--sizes" bench --backend cpu --sizes abc
expect2 exit_bench_bad_steps "--steps" bench --backend cpu --steps 0
expect2 exit_bench_bad_warmup "--warmup" bench --backend cpu --warmup 0
expect2 exit_bench_bad_scene "time.ned" bench --backend cpu --sizes 1000 --set time.ned=1
expect2 exit_bench_bad_geometry "--geometry" bench --backend cpu --geometry sphere
expect2 exit_bench_emitter_scene "has no [[fluid]] block" bench --backend cpu --sizes 1000 \
  --scene "$src/configs/water_jet.toml"
# bench --scene keeps the scene's geometry and scales its spacing to the count asked for.
if "$exe" bench --backend cpu --scene "$src/configs/validation/hydrostatic_tank.toml" --sizes 2000 \
     --steps 1 --warmup 1 --repeats 1 --json "$tmp/bench.json" >"$tmp/bench.txt" 2>&1 &&
   python3 - "$tmp/bench.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))[0]
assert r["geometry"] == "scene" and r["status"] == "ok", r
assert abs(r["fluid"] - 2000) <= 0.15 * 2000, r["fluid"]
# the tank's column 0.1 x 0.1 x 0.2 m at that spacing: about 2000 sites
assert abs(r["spacing_m"] - (0.002 / 2000) ** (1 / 3)) < 0.1 * r["spacing_m"], r["spacing_m"]
PY
then ok "bench_scene_geometry: the hydrostatic tank at about 2000 fluid particles"
else bad "bench_scene_geometry: $(tail -3 "$tmp/bench.txt")"; fi
"$exe" --help >/dev/null 2>&1 && "$exe" run --help >/dev/null 2>&1 && "$exe" --version >/dev/null 2>&1 \
  && ok "exit_help_and_version: 0" || bad "exit_help_and_version: --help or --version did not exit 0"
"$exe" run "$base" --out "$tmp/gpu" --set particles.spacing=0.05 --max-steps 1 >"$tmp/o.txt" 2>"$tmp/e.txt"
if grep -q "no usable GPU" "$tmp/o.txt"; then
  bad "gpu_notice: the 'no usable GPU' notice went to stdout"
elif grep -q "no usable GPU" "$tmp/e.txt" || grep -q "^GPU 0" "$tmp/o.txt"; then
  ok "gpu_notice: on stderr ($(grep -m1 "GPU" "$tmp/e.txt" "$tmp/o.txt" | cut -c1-100))"
else
  bad "gpu_notice: neither the notice nor a GPU line: $(cat "$tmp/e.txt")"
fi

# ---- one bad-key message under mpirun -------------------------------------------------------------
if [ -n "${MPIEXEC:-}" ]; then
  out=$(timeout 60 "$MPIEXEC" -np 2 "$exe" run "$base" --set time.ned=1 --out "$tmp/m" 2>&1); code=$?
  n=$(grep -c "time.ned" <<<"$out")
  [ $code -eq 2 ] && [ "$n" -eq 1 ] && ok "mpi_one_message (exit 2, 1 message at 2 ranks)" \
    || bad "mpi_one_message: exit $code, $n messages: $out"
  out=$(timeout 60 "$MPIEXEC" -np 2 "$exe" run "$base" --bogus 2>&1); code=$?
  n=$(grep -c "bogus" <<<"$out")
  [ $code -eq 2 ] && [ "$n" -eq 1 ] && ok "mpi_one_usage_message (exit 2, 1 message)" \
    || bad "mpi_one_usage_message: exit $code, $n messages: $out"
else
  echo "skip mpi_one_message: MPIEXEC not set"
fi
# ---- dt_underflow: a step that does not advance time ------------------------------------------
out=$("$exe" run "$base" "${small[@]}" --set time.dt_max=1e-30 --set output.interval=0 \
      --out "$tmp/dt" 2>&1); code=$?
if [ $code -eq 3 ] && grep -q "time.dt_max" <<<"$out"; then
  ok "dt_underflow (exit 3): $(grep -m1 "time.dt_max" <<<"$out" | cut -c1-160)"
else
  bad "dt_underflow: exit $code: $(tail -3 <<<"$out")"
fi

# ---- splash_exit: a jet through the open top of a small domain ---------------------------------
out=$("$exe" run "$base" "${small[@]}" --set container.open_top=true \
      --set 'fluid[0].velocity=[0,0,8]' --set output.interval=0 --out "$tmp/splash" 2>&1); code=$?
if [ $code -eq 3 ] && grep -q "domain.max\[2\]" <<<"$out" && grep -q "particle id" <<<"$out"; then
  ok "splash_exit (exit 3): $(grep -m1 "left the domain" <<<"$out" | cut -c1-160)"
else
  bad "splash_exit: exit $code: $(tail -3 <<<"$out")"
fi

# ---- restart_hint: stop with a signal, follow the printed command ------------------------------
d="$tmp/rh"
"$exe" run "$base" --backend cpu --set particles.spacing=0.05 --set output.interval=0.005 \
  --set checkpoint.wall_limit=0.2 --set time.end=0.3 --out "$d" >"$tmp/rh1.log" 2>&1
hint=$(grep -o "continue (at any rank count) with: .*" "$tmp/rh1.log" | sed 's/continue (at any rank count) with: //')
if [ -z "$hint" ]; then
  bad "restart_hint: no hint printed: $(tail -3 "$tmp/rh1.log")"
else
  cmd=${hint/#sph /\"$exe\" }
  eval "$cmd --set checkpoint.wall_limit=0 --set time.end=0.02" >"$tmp/rh2.log" 2>&1; code=$?
  if [ $code -ne 0 ]; then
    bad "restart_hint: '$hint' exited $code: $(tail -3 "$tmp/rh2.log")"
  elif ! grep -q "this run: .* steps from step" "$tmp/rh2.log"; then
    bad "restart_hint: the summary does not say what the restarted run did: $(grep done: "$tmp/rh2.log")"
  elif ! grep -q '"energy_drift_run": [-0-9.e]' "$d/diagnostics.json"; then
    bad "restart_hint: diagnostics.json lacks the whole-run drift: $(grep drift "$d/diagnostics.json")"
  else
    ok "restart_hint: '$(cut -c1-80 <<<"$hint")...' continued; $(grep -o 'done: .*steps from step [0-9]*)' "$tmp/rh2.log")"
  fi
fi
exit $fail
