# A real one-node Slurm (Debian's slurmctld, slurmd, munge) started by hand, without systemd,
# as shared/COMPONENTS.md describes. Source it, then:
#   slurm_start DIR   config, state, spool and logs under DIR; exports SLURM_CONF; waits for idle
#   slurm_stop        scontrol shutdown, waits for both daemons, stops munged if we started it
#   slurm_job_log ID  what slurmctld and slurmd logged about job ID (for failure messages)
# The node has two fake GPUs (gres gpu:2 on /dev/null and /dev/zero: Slurm drops file-less GPUs) so that the job scripts'
# --gpus-per-task=1 is scheduled as on a GPU cluster; the runs use the CPU backend.

slurm_start() {
  local dir=$1
  SLURM_DIR=$dir
  mkdir -p "$dir"/{state,spool,log}
  for b in munged slurmctld slurmd sinfo sbatch scontrol; do
    command -v "$b" >/dev/null || [ -x "/usr/sbin/$b" ] ||
      { echo "slurm: '$b' not found: install slurmctld slurmd slurm-client munge (jobs/setup.sh)"; return 1; }
  done
  # Never beside another Slurm (a site's, or one a killed test left): the ports are taken.
  if pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null; then
    echo "slurm: a slurmctld/slurmd already runs (pids $(pgrep -x -d, 'slurmctld|slurmd')); stop it first"
    return 1
  fi
  # munged runs as user munge with its socket in /run/munge; reuse one that already runs.
  SLURM_STARTED_MUNGE=""
  if ! pgrep -x munged >/dev/null; then
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    chmod 0755 /run/munge
    [ -f /etc/munge/munge.key ] || { echo "slurm: /etc/munge/munge.key missing"; return 1; }
    runuser -u munge -- /usr/sbin/munged || { echo "slurm: munged did not start"; return 1; }
    SLURM_STARTED_MUNGE=$(cat /run/munge/munged.pid 2>/dev/null)
  fi
  # Not nproc: it follows OMP_NUM_THREADS (1 in the tests), and a 1-CPU node fits no 2-rank job.
  local cpus; cpus=$(getconf _NPROCESSORS_ONLN)
  cat >"$dir/slurm.conf" <<EOF
ClusterName=sphtest
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
MpiDefault=pmix
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
GresTypes=gpu
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ReturnToService=2
KillWait=10
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus Gres=gpu:2 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  cat >"$dir/gres.conf" <<EOF
NodeName=localhost Name=gpu File=/dev/null
NodeName=localhost Name=gpu File=/dev/zero
EOF
  export SLURM_CONF=$dir/slurm.conf
  /usr/sbin/slurmctld -i || { echo "slurm: slurmctld did not start"; cat "$dir/log/slurmctld.log"; return 1; }
  /usr/sbin/slurmd -N localhost || { echo "slurm: slurmd did not start"; cat "$dir/log/slurmd.log"; return 1; }
  local i
  for i in $(seq 1 100); do
    [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && { echo "slurm: node idle after $((i / 5)) s"; return 0; }
    sleep 0.2
  done
  echo "slurm: the node did not become idle: $(sinfo -h -o '%T %E' 2>&1)"
  tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log"
  return 1
}

slurm_stop() {
  [ -n "${SLURM_DIR:-}" ] || return 0
  local pids="" f
  for f in "$SLURM_DIR/slurmctld.pid" "$SLURM_DIR/slurmd.pid"; do
    [ -f "$f" ] && pids="$pids $(cat "$f")"
  done
  scancel --quiet --user=root 2>/dev/null
  scontrol shutdown >/dev/null 2>&1
  local p i
  for p in $pids; do
    for i in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$p" 2>/dev/null && kill -KILL "$p"
  done
  # Wait until munged has gone: a slurm_start right after (the next run) would otherwise find the
  # dying munged, reuse it, and lose its socket seconds later (every munge call then fails).
  if [ -n "${SLURM_STARTED_MUNGE:-}" ]; then
    kill "$SLURM_STARTED_MUNGE" 2>/dev/null
    for i in $(seq 1 50); do kill -0 "$SLURM_STARTED_MUNGE" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$SLURM_STARTED_MUNGE" 2>/dev/null && kill -KILL "$SLURM_STARTED_MUNGE"
  fi
  for p in $pids $SLURM_STARTED_MUNGE; do
    for i in $(seq 1 25); do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
  done
  SLURM_DIR=""
}

slurm_job_log() {
  [ -n "${SLURM_DIR:-}" ] || return 0
  local id=$1
  grep -hE "JobId=$id([^0-9]|\$)|[Jj]ob $id([^0-9]|\$)|\[$id\.[a-z0-9]+\]" \
    "$SLURM_DIR/log/slurmctld.log" "$SLURM_DIR/log/slurmd.log" 2>/dev/null | sort | tail -n 40 |
    sed 's/^/     slurm: /'
}
