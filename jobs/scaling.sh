#!/usr/bin/env bash
# Scaling of the dam break over MPI ranks (src/dist/domain.h: one Simulation, the exchange on
# each rank's device). One rank per GPU by node-local rank; ranks share GPUs round-robin when
# there are more ranks than GPUs (the lent machines have one).
#   bash jobs/scaling.sh [build-dir] [baseline-build-dir]
# Environment: RANKS (default "1 2"), SIZES (total fluid particles, default "1000000 4000000"),
# STEPS (default 50), BACKEND (auto|cuda|cpu), SOLVER (wcsph|pcisph), SETS (extra key=value
# settings, e.g. "distribution.overlap=false"), HIDDEN_MS (the device time that runs beside the
# ghost records' exchange at the largest size per rank: the owned particles' sort and the interior
# pieces' fluid density, e.g. `sph bench`'s keys+sort + density x the interior share the 2-rank
# log prints; the model then hides that much of the exchange; SORT_MS is the older name),
# REPORT_ONLY=1 (no runs: scaling.md again from the logs in $OUT).
# Each size runs at every rank count with the spacing that gives that many fluid particles
# (the column is 0.4 x 0.6 x 0.8 m: n = 0.192 m^3 / dx^3), no output. With a baseline build
# (e.g. an older commit) its one-rank run is timed in the same call beside this build's.
# Writes $OUT/scaling.md: ms per step (stepping wall time / steps), the exchange's parts (slowest
# rank), PCIe and MPI bytes per step by part against the model bytes-per-particle x particles,
# and a model for 2-8 GPUs in a node and 2 nodes from the measured volumes and times.
set -uo pipefail
b=${1:-build}
base=${2:-}
out=${OUT:-out/scaling}
mkdir -p "$out"
RANKS=${RANKS:-"1 2"}
SIZES=${SIZES:-"1000000 4000000"}
STEPS=${STEPS:-50}
BACKEND=${BACKEND:-auto}
SOLVER=${SOLVER:-wcsph}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
spacing() { python3 -c "print(f'{(0.192/$1)**(1/3):.6g}')"; }

# run NAME NP FLUID EXE
run() {
  local name=$1 np=$2 n=$3 exe=$4
  local dx; dx=$(spacing "$n")
  local log="$out/$name.log"
  local cmd=("$exe" run configs/dam_break.toml --backend "$BACKEND" --set "particles.spacing=$dx"
             --set "solver.method=\"$SOLVER\"" --set output.interval=0 --set time.end=100
             --max-steps "$STEPS" --out "/tmp/scaling_$name" --overwrite)
  for kv in ${SETS:-}; do cmd+=(--set "$kv"); done
  [ "$np" -gt 1 ] && cmd=(mpirun -np "$np" --bind-to none "${cmd[@]}")
  echo "+ ${cmd[*]}" >"$log"
  "${cmd[@]}" >>"$log" 2>&1
  echo "rc=$?" >>"$log"
  echo "$name: $(grep -E "done:|exchange" "$log" | tr '\n' ' ')"
}

for n in $SIZES; do
  [ "${REPORT_ONLY:-0}" = 1 ] && break
  [ -n "$base" ] && run "n${n}_base_np1" 1 "$n" "$base/sph"
  for np in $RANKS; do run "n${n}_np${np}" "$np" "$n" "$b/sph"; done
done

python3 - "$out" "$SIZES" "$RANKS" "${HIDDEN_MS:-${SORT_MS:-0}}" <<'PY'
import glob, os, re, sys
out, sizes, ranks = sys.argv[1], sys.argv[2].split(), sys.argv[3].split()
sort_ms = float(sys.argv[4])
def parse(name):
    p = os.path.join(out, name + ".log")
    if not os.path.exists(p): return None
    t = open(p).read()
    r = {"rc": int(re.search(r"rc=(\d+)", t).group(1)) if re.search(r"rc=(\d+)", t) else -1}
    m = re.search(r"done: (\d+) steps to t = \S+ s in ([0-9.]+) s", t)
    r["ms"] = 1e3 * float(m.group(2)) / float(m.group(1)) if m else float("nan")
    m = re.search(r"(\d+) fluid \+ (\d+) boundary", t)
    r["fluid"], r["boundary"] = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    m = re.search(r"exchange ms per step \(slowest rank\): migrate (\S+) halo (\S+) sort (\S+) refresh (\S+);", t)
    r["parts"] = [float(x) for x in m.groups()] if m else None
    m = re.search(r"interior pieces \(no ghost reaches them\): ([0-9.]+)% .*?their fluid density ran (during|after)", t)
    r["interior"] = (float(m.group(1)), m.group(2) == "during") if m else None
    m = re.search(r"per step and rank \(the most of any rank\): ([0-9.]+) host synchronisations with the device, ([0-9.]+) MPI messages sent", t)
    r["latencies"] = (float(m.group(1)), float(m.group(2))) if m else None
    m = re.search(r"exchange per step \(all ranks\): (\S+) migrants, (\S+) ghosts; PCIe bytes: migrants (\S+) .*?ghosts (\S+) \(model .*? = (\S+)\), refresh (\S+)(?: \(model .*? = (\S+)\))?, control (\S+); MPI bytes: migrants (\S+), ghosts (\S+), refresh (\S+), control (\S+)", t)
    if m:
        g = [float(x) if x else float("nan") for x in m.groups()]
        r.update(migrants=g[0], ghosts=g[1], pcie_mig=g[2], pcie_ghost=g[3], model_ghost=g[4],
                 pcie_refresh=g[5], model_refresh=g[6], pcie_control=g[7], mpi_mig=g[8],
                 mpi_ghost=g[9], mpi_refresh=g[10], mpi_control=g[11])
    return r
L = ["# Scaling of the dam break over MPI ranks", "",
     "ms/step = stepping wall time / steps; exchange parts are the slowest rank's ms per step;",
     "bytes are per step summed over the ranks (PCIe: host <-> device as counted by the backend).", "",
     "| fluid | build | ranks | rc | ms/step | vs 1 rank | migrate | halo | sort | refresh | ghosts | migrants |",
     "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
bytes_rows = []
for n in sizes:
    one = parse(f"n{n}_np1")
    for name, label in [(f"n{n}_base_np1", "baseline")] + [(f"n{n}_np{p}", "this") for p in ranks]:
        r = parse(name)
        if not r: continue
        np_ = int(name.rsplit("np", 1)[1])
        rel = r["ms"] / one["ms"] if one and one["ms"] == one["ms"] else float("nan")
        pa = r["parts"] or ["", "", "", ""]
        f = lambda x: f"{x:.3f}" if isinstance(x, float) else ""
        L.append(f"| {r['fluid']:,} | {label} | {np_} | {r['rc']} | {r['ms']:.3f} | {rel:.3f} | "
                 + " | ".join(f(x) for x in pa) + f" | {int(r.get('ghosts', 0)):,} | {r.get('migrants', 0):.0f} |")
        if "ghosts" in r:
            bytes_rows.append((r, np_))
if bytes_rows:
    L += ["", "## Bytes per step (all ranks) against the model", "",
          "Model: a ghost crosses PCIe twice as a 48-byte record (down on the sender, up on the receiver), a migrant likewise; the WCSPH refreshes move 8 bytes (rho, p) per ghost twice (the fluid ghosts after the fluid density pass, the wall ghosts after the wall pressure pass).", "",
          "| fluid | ranks | ghosts | PCIe ghosts | model | ratio | PCIe refresh | model | ratio | PCIe migrants | model (96 B x migrants) | PCIe control | MPI ghosts+refresh+migrants+control |",
          "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r, p in bytes_rows:
        mr = 2 * 8 * r["ghosts"]
        L.append(f"| {r['fluid']:,} | {p} | {r['ghosts']:,.0f} | {r['pcie_ghost']:,.0f} | {r['model_ghost']:,.0f} | "
                 f"{r['pcie_ghost'] / max(r['model_ghost'], 1):.3f} | {r['pcie_refresh']:,.0f} | {mr:,.0f} | "
                 f"{r['pcie_refresh'] / max(mr, 1):.3f} | {r['pcie_mig']:,.0f} | {96 * r['migrants']:,.0f} | "
                 f"{r['pcie_control']:,.0f} | {r['mpi_ghost'] + r['mpi_refresh'] + r['mpi_mig'] + r['mpi_control']:,.0f} |")
# Weak-scaling model from the largest size: one rank's step T1 at n particles per rank (measured),
# the ghosts per rank (measured at 2 ranks, scaled to n per rank as an interface ~ (n/P)^(2/3);
# a rank inside the Z-order chain has neighbours on two faces from 4 ranks on), and explicit
# per-step costs: PCIe for the ghost records, MPI through host memory or the network, a latency
# per synchronisation and message, and the load imbalance of the 2-rank run (fluid per rank
# against the mean); the refreshes overlap the rest of their pass.
big = sizes[-1]
r1, r2 = parse(f"n{big}_np1"), parse(f"n{big}_np2")
if r1 and r2 and r2.get("ghosts"):
    t = open(os.path.join(out, f"n{big}_np2.log")).read()
    fl = [int(x) for x in re.findall(r"particles \((\d+) fluid\)", t)]
    imb = max(fl) / (sum(fl) / len(fl)) if fl else 1.0
    n = r1["fluid"] + r1["boundary"]
    T1 = r1["ms"]
    g_half = r2["ghosts"] / 2  # per rank at n/2 particles per rank, one face
    # Device synchronisations and MPI messages per step (measured at 2 ranks where the log says;
    # 6 collectives added: dt, guards, counts), s each.
    measured = r2.get("latencies")
    syncs, msgs = (measured[0], measured[1] + 6) if measured else (25, 12)
    lat = 15e-6
    L += ["", f"## Weak-scaling model ({n:,} particles per rank, T1 = {T1:.2f} ms measured at one rank)", "",
          f"Inputs measured here: {g_half:,.0f} ghosts per rank at 2 ranks and {n // 2:,} particles per rank "
          f"({100 * g_half / (n / 2):.2f}%); fluid load of the busiest rank {imb:.3f} x the mean (distribution.wall_weight as run).",
          f"Assumed: ghosts per rank at n per rank = {2 ** (2 / 3):.2f} x that (interface ~ (n/P)^(2/3)), x 2 from 4 ranks on (two faces);",
          "device time T1 x (1 + ghosts/n) x imbalance; PCIe 25 GB/s each way for the ghost records (48 B down + 48 B up per ghost);",
          "MPI payload of the records (48 B per ghost) through host memory at 10 GB/s in a node (Open MPI not CUDA-aware), at 150 GB/s",
          f"with CUDA-aware MPI over NVLink, 12.5 / 25 GB/s over InfiniBand 100 / 200 Gb/s; {syncs:.1f} synchronisations and {msgs:.1f} messages per",
          f"step ({'measured at 2 ranks, messages + 6 collectives' if measured else 'assumed'}) at {lat * 1e6:.0f} us each. Received records land in pinned buffers (no staging copy). The refreshes (8 B per ghost each way,",
          "twice per step) overlap the rest of their pass (distribution.overlap) and are not counted; the ghost records' PCIe and MPI time",
          f"runs beside the owned particles' sort and the interior pieces' fluid density (distribution.overlap), which hide {sort_ms:.2f} ms of it (HIDDEN_MS"
          + (", not given: nothing hidden" if sort_ms <= 0 else "") + ")"
          + (f"; interior pieces at 2 ranks: {r2['interior'][0]:.1f}%, their density ran {'during' if r2['interior'][1] else 'after'} the exchange" if r2.get("interior") else "") + ".",
          "Last column: balanced, and the records hidden entirely.", "",
          "| configuration | ghosts per rank | device ms | PCIe ms | MPI ms | latency ms | step ms | efficiency | balanced, records hidden |",
          "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for label, p, link in [("2 GPUs, one node", 2, 10e9), ("4 GPUs, one node", 4, 10e9),
                           ("8 GPUs, one node", 8, 10e9), ("8 GPUs, one node, CUDA-aware NVLink", 8, 150e9),
                           ("2 nodes x 8 GPUs, IB 100 Gb/s", 16, 12.5e9), ("2 nodes x 8 GPUs, IB 200 Gb/s", 16, 25e9)]:
        g = g_half * 2 ** (2 / 3) * (1 if p == 2 else 2)
        dev = T1 * (1 + g / n) * imb
        pcie = g * 96 / 25e9 * 1e3
        mpi = g * 48 / link * 1e3
        latency = (syncs + msgs) * lat * 1e3
        step = dev + max(0.0, pcie + mpi - sort_ms) + latency
        ideal = T1 * (1 + g / n) + latency  # balanced, the records' exchange hidden as well
        L.append(f"| {label} | {g:,.0f} | {dev:.2f} | {pcie:.2f} | {mpi:.2f} | {latency:.2f} | "
                 f"{step:.2f} | {T1 / step:.1%} | {T1 / ideal:.1%} |")
open(os.path.join(out, "scaling.md"), "w").write("\n".join(L) + "\n")
print("\n".join(L))
PY
