#!/usr/bin/env bash
# Strong and weak scaling of the distributed dam break (issue 8): one MPI rank per GPU on one
# host (ranks share GPUs round-robin when there are fewer GPUs than ranks).
#   bash jobs/scaling.sh [build-dir]
# Environment: RANKS (default "1 2"), STRONG (fluid particles, default 16000000), WEAK (fluid
# particles per rank, default 4000000), STEPS (default 20), BACKEND (auto|cuda|cpu).
# For each mode and rank count it runs the scene configs/dam_break.toml with the spacing that
# gives that many fluid particles (the column is 0.4 x 0.6 x 0.8 m: n = 0.192 m^3 / dx^3), no
# output; rank count 1 runs twice: the plain single-device path (the reference time T1) and the
# MPI driver on one rank (its overhead). Writes $OUT/scaling.md (table) and one log per run;
# the rows give ms per step split into the MPI driver's parts (slowest rank each):
# device passes, host<->device transfers, halo exchange, migration + reductions, host work.
set -uo pipefail
b=${1:-build}
out=${OUT:-out/scaling}
mkdir -p "$out"
RANKS=${RANKS:-"1 2"}
STRONG=${STRONG:-16000000}
WEAK=${WEAK:-4000000}
STEPS=${STEPS:-20}
BACKEND=${BACKEND:-auto}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
gpus=$(nvidia-smi -L 2>/dev/null | wc -l)
spacing() { python3 -c "print(f'{(0.192/$1)**(1/3):.6g}')"; }

# run NAME NP FLUID [extra args]: prints the table row fields into $out/NAME.row
run() {
  local name=$1 np=$2 n=$3; shift 3
  local dx; dx=$(spacing "$n")
  local log="$out/$name.log"
  local cmd=("$b/sph" run configs/dam_break.toml --backend "$BACKEND" --set "particles.spacing=$dx"
             --set output.interval=0 --set time.end=100 --max-steps "$STEPS" --out "/tmp/scaling_$name"
             --overwrite "$@")
  if [ "$np" -gt 1 ] || [[ " $* " == *" --distributed "* ]]; then
    cmd=(mpirun -np "$np" --bind-to none "${cmd[@]}")
  fi
  echo "+ ${cmd[*]}" >"$log"
  "${cmd[@]}" >>"$log" 2>&1
  local rc=$?
  python3 - "$log" "$name" "$np" "$rc" >"$out/$name.row" <<'PY'
import re, sys
log, name, np, rc = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
t = open(log).read()
def f(pat, default=float("nan")):
    m = re.search(pat, t)
    return float(m.group(1).replace(",", "")) if m else default
parts = {}
m = re.search(r"phases per step \(ms, slowest rank\): (.*)", t)
if m:
    v = m.group(1).split()
    parts = {v[i]: float(v[i + 1]) for i in range(0, len(v) - 1, 2)}
steps = f(r"done: (\d+) steps")
wall = f(r"steps to t = [0-9.e+-]+ s in ([0-9.]+) s")
parts_n = f(r"(\d+) fluid \+", f(r"fluid particles: (\d+)"))
print("|".join(str(x) for x in [name, np, rc, steps, wall,
      parts.get("device", ""), parts.get("transfer", ""), parts.get("halo", ""),
      parts.get("migration", ""), parts.get("host", ""), parts.get("total", ""),
      f(r"halo (\d+) bytes", ""), f(r"(\d+) ghosts in all", "")]))
PY
  echo "$name np=$np rc=$rc: $(grep -E "^\S*done:|phases per step" "$log" | tr '\n' ' ')"
}

for np in $RANKS; do
  if [ "$np" -eq 1 ]; then
    run strong_plain 1 "$STRONG"
    run strong_np1 1 "$STRONG" --distributed
    run weak_plain 1 "$WEAK"
    run weak_np1 1 "$WEAK" --distributed
  else
    run "strong_np$np" "$np" "$STRONG"
    run "weak_np$np" "$np" $((WEAK * np))
  fi
done

python3 - "$out" "$gpus" "$STRONG" "$WEAK" "$RANKS" <<'PY'
import glob, math, os, sys
out, gpus, strong, weak, ranks = sys.argv[1], int(sys.argv[2] or 0), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5].split()
rows = {}
for p in glob.glob(os.path.join(out, "*.row")):
    v = open(p).read().strip().split("|")
    if len(v) < 13: continue
    num = lambda s: float(s) if s not in ("", "nan") else float("nan")
    rows[v[0]] = dict(np=int(v[1]), rc=int(v[2]), steps=num(v[3]), wall=num(v[4]), device=num(v[5]),
                      transfer=num(v[6]), halo=num(v[7]), migration=num(v[8]), host=num(v[9]),
                      total=num(v[10]), halo_bytes=num(v[11]), ghosts=num(v[12]))
def gi(x): return "" if x != x else f"{int(x):,}"
def ms(r): return 1e3 * r["wall"] / r["steps"] if r["steps"] == r["steps"] and r["steps"] > 0 else float("nan")
L = [f"# Scaling of the distributed dam break", "",
     f"GPUs visible: {gpus}; ranks share GPUs round-robin when there are more ranks than GPUs.",
     "ms/step = wall time of the step loop / steps (T); parts are the MPI driver's, slowest rank each.", "",
     "| mode | ranks | fluid | rc | ms/step | device | transfer | halo | migration | host | efficiency | halo B/step | ghosts |",
     "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
for mode, n1 in (("strong", strong), ("weak", weak)):
    base = rows.get(f"{mode}_plain")
    t1 = ms(base) if base else float("nan")
    for name in [f"{mode}_plain", f"{mode}_np1"] + [f"{mode}_np{p}" for p in ranks if p != "1"]:
        r = rows.get(name)
        if not r: continue
        p = r["np"]
        n = n1 if mode == "strong" else n1 * p
        t = ms(r)
        eff = (t1 / (p * t) if mode == "strong" else t1 / t) if t == t else float("nan")
        g = lambda k: "" if r[k] != r[k] else f"{r[k]:.2f}"
        label = "single-device path" if name.endswith("plain") else "MPI driver"
        L.append(f"| {mode} ({label}) | {p} | {n:,} | {r['rc']} | {t:.2f} | {g('device')} | {g('transfer')} | "
                 f"{g('halo')} | {g('migration')} | {g('host')} | {eff:.2f} | "
                 f"{gi(r['halo_bytes'])} | {gi(r['ghosts'])} |")
# Communication model from the measured 2-rank halo: ghosts of a rank ~ k (n/P)^(2/3) (the
# surface of its Z-order range), bytes per ghost as measured.
r2 = rows.get("weak_np2")
if r2 and r2["ghosts"] == r2["ghosts"] and r2["ghosts"] > 0:
    n2 = 2 * weak
    k = (r2["ghosts"] / 2) / (n2 / 2) ** (2 / 3)
    bpg = r2["halo_bytes"] / r2["ghosts"]
    L += ["", "## Communication model (from the measured 2-rank weak run)", "",
          f"ghosts per rank ~ {k:.3g} (n/P)^(2/3) with n/P fluid particles per rank; {bpg:.1f} halo bytes per ghost per step.",
          "Times at 25 GB/s (PCIe 5 x16 through host staging, one direction) and 300 GB/s (NVLink, CUDA-aware MPI).", "",
          "| ranks | n/P (weak) | ghosts per rank | halo MB/step per rank | ms at 25 GB/s | ms at 300 GB/s |",
          "|---:|---:|---:|---:|---:|---:|"]
    for p in (2, 4, 8):
        g = k * weak ** (2 / 3)
        # interior ranks of a Z-order split have neighbours on every side: assume twice the 2-rank
        # surface from 4 ranks on (a rank at the end of the curve has one side only).
        g *= 1.0 if p == 2 else 2.0
        mb = g * bpg / 1e6
        L.append(f"| {p} | {weak:,} | {int(g):,} | {mb:.1f} | {mb / 25e3 * 1e3:.2f} | {mb / 300e3 * 1e3:.3f} |")
open(os.path.join(out, "scaling.md"), "w").write("\n".join(L) + "\n")
print("\n".join(L))
PY
