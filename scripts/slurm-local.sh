#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for trying and testing hydra/launcher=slurm
# (docs/cluster.md): `scripts/slurm-local.sh up|down|status`, or `make slurm-up` / `slurm-down`.
#
# up:   installs Debian's slurm-wlm, slurmdbd, munge and mariadb-server if missing (apt-get, as
#       root), writes slurm.conf, cgroup.conf and slurmdbd.conf for one node (this machine's CPUs
#       and memory, as `slurmd -C` finds them; one partition) into $SLURM_LOCAL_DIR, starts
#       munged, mariadbd, slurmdbd, slurmctld and slurmd from there, registers the cluster and an
#       account with sacctmgr, and waits until sinfo shows the node idle. Running it again with
#       everything up does nothing.
# down: cancels the jobs left in the queue, stops the five daemons (the files stay; `up` starts
#       them again).
#
# Everything lives in $SLURM_LOCAL_DIR (default: outputs/slurm in the checkout): configs, the
# munge key, the database, logs, sockets, state. The machine's own /etc/slurm, /etc/munge and
# MariaDB are not touched. The SLURM commands find this cluster through SLURM_CONF:
#   export SLURM_CONF=$SLURM_LOCAL_DIR/slurm.conf
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="$(realpath -m "${SLURM_LOCAL_DIR:-$ROOT/outputs/slurm}")"
CLUSTER=rllab3
ACCOUNT=rllab3
PARTITION=debug
DB_PORT="${SLURM_LOCAL_DB_PORT:-13306}"
PACKAGES=(slurm-wlm slurmdbd munge mariadb-server)
export SLURM_CONF="$DIR/slurm.conf"

say() { echo "slurm-local: $*"; }
die() { echo "slurm-local: error: $*" >&2; exit 1; }

# ----------------------------------------------------------------------------- install
install_packages() {
  local missing=() pkg
  for pkg in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || missing+=("$pkg")
  done
  [[ ${#missing[@]} -eq 0 ]] && return
  command -v apt-get >/dev/null || die "missing ${missing[*]} and no apt-get: install them yourself"
  [[ $(id -u) -eq 0 ]] || die "missing ${missing[*]}: run as root, or apt-get install them first"
  say "installing ${missing[*]} (apt-get)"
  local start=$SECONDS
  # policy-rc.d-less machines would start the packages' own daemons; ours run from $DIR.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" \
    >"$DIR/apt.log" 2>&1 || {
    DEBIAN_FRONTEND=noninteractive apt-get update -q >>"$DIR/apt.log" 2>&1
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" \
      >>"$DIR/apt.log" 2>&1 || die "apt-get install failed: see $DIR/apt.log"
  }
  say "installed in $((SECONDS - start)) s"
}

# ----------------------------------------------------------------------------- configs
write_configs() {
  mkdir -p "$DIR"/{munge,mysql,state,spool,log,run}
  chmod 755 "$DIR/munge"  # the socket is in it: every user's jobs and commands reach munged
  if [[ ! -s $DIR/munge/munge.key ]]; then
    mungekey --create --keyfile="$DIR/munge/munge.key" --force
    chmod 600 "$DIR/munge/munge.key"
  fi
  [[ -s $DIR/db.pass ]] || { head -c 18 /dev/urandom | base64 | tr -d '/+=' >"$DIR/db.pass"; }
  chmod 600 "$DIR/db.pass"

  local node auth
  # The node as slurmd sees it (CPUs, sockets, cores, RealMemory), so mem_gb requests fit it.
  node="$(slurmd -C | head -1)"
  auth="AuthType=auth/munge
AuthInfo=socket=$DIR/munge/munge.socket.2"
  cat >"$DIR/slurm.conf" <<EOF
# Written by scripts/slurm-local.sh: one node on localhost.
ClusterName=$CLUSTER
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmUser=root
SlurmdUser=root
$auth
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# linuxproc/affinity need no writable cgroup tree (containers, sandboxes); a job is bound to
# the cores it asked for (--cpus-per-task) all the same.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
TaskPluginParam=Cores
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
# Short intervals: a laptop's cluster answers quickly; jobs of a few seconds are the norm.
SlurmctldTimeout=30
SlurmdTimeout=60
InactiveLimit=0
MinJobAge=300
KillWait=30
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
# For slurmdbd's connections this names munged's socket (as AuthInfo does for the others).
AccountingStoragePass=$DIR/munge/munge.socket.2
AccountingStorageEnforce=associations
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30
JobCompType=jobcomp/none
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  cat >"$DIR/cgroup.conf" <<EOF
# Written by scripts/slurm-local.sh. No cgroup plugin is used (see slurm.conf); this file
# keeps slurmd from looking for /etc/slurm/cgroup.conf.
CgroupPlugin=autodetect
IgnoreSystemd=yes
EOF
  (
    umask 077
    cat >"$DIR/slurmdbd.conf" <<EOF
# Written by scripts/slurm-local.sh: accounting in the MariaDB server under $DIR/mysql.
$auth
DbdHost=localhost
SlurmUser=root
LogFile=$DIR/log/slurmdbd.log
PidFile=$DIR/run/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DB_PORT
StorageUser=slurm
StoragePass=$(cat "$DIR/db.pass")
StorageLoc=slurm_acct_db
EOF
  )
  chmod 600 "$DIR/slurmdbd.conf"
}

# ----------------------------------------------------------------------------- daemons
pid_alive() { [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

wait_until() {  # wait_until SECONDS WHAT COMMAND...: until COMMAND succeeds
  local limit=$1 what=$2
  local deadline=$((SECONDS + limit))
  shift 2
  while ((SECONDS < deadline)); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 0.25
  done
  die "$what did not come up within $limit s (logs: $DIR/log/)"
}

start_munge() {
  pid_alive "$DIR/run/munged.pid" && return
  munged --key-file="$DIR/munge/munge.key" --socket="$DIR/munge/munge.socket.2" \
    --pid-file="$DIR/run/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/munge/munged.seed" --force
  wait_until 10 munged sh -c "munge -n -S '$DIR/munge/munge.socket.2' | unmunge -S '$DIR/munge/munge.socket.2'"
}

mysql_cmd() { mariadb --no-defaults -S "$DIR/run/mysqld.sock" -u root "$@"; }

start_mariadb() {
  if ! pid_alive "$DIR/run/mysqld.pid"; then
    if [[ ! -d $DIR/mysql/mysql ]]; then
      mariadb-install-db --no-defaults --datadir="$DIR/mysql" --user=root \
        --auth-root-authentication-method=socket --skip-test-db \
        >"$DIR/log/mariadb-install.log" 2>&1 ||
        die "mariadb-install-db failed: see $DIR/log/mariadb-install.log"
    fi
    run_mariadbd
  fi
  wait_until 60 mariadbd mysql_cmd -e "select 1"
  local pass
  pass="$(cat "$DIR/db.pass")"
  mysql_cmd -e "CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$pass';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1'; FLUSH PRIVILEGES;"
}

run_mariadbd() {
  mariadbd --no-defaults --datadir="$DIR/mysql" --user=root --bind-address=127.0.0.1 \
    --port="$DB_PORT" --socket="$DIR/run/mysqld.sock" --pid-file="$DIR/run/mysqld.pid" \
    --log-error="$DIR/log/mariadb.log" --innodb-buffer-pool-size=256M --innodb-lock-wait-timeout=900 --skip-name-resolve \
    >/dev/null 2>&1 &
}

start_slurm() {
  if ! pid_alive "$DIR/run/slurmdbd.pid"; then
    slurmdbd
    wait_until 60 slurmdbd sacctmgr -n list cluster
  fi
  if ! sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER"; then
    sacctmgr -i add cluster "$CLUSTER" >/dev/null
  fi
  if ! sacctmgr -n -P list account format=account | grep -qx "$ACCOUNT"; then
    sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description=rllab3 organization=rllab3 \
      >/dev/null
  fi
  local user
  for user in $(id -un) ${SUDO_USER:-}; do  # root, and who ran `sudo make slurm-up`
    if ! sacctmgr -n -P list assoc cluster="$CLUSTER" user="$user" format=user | grep -qx "$user"; then
      sacctmgr -i add user "$user" account="$ACCOUNT" cluster="$CLUSTER" >/dev/null
    fi
  done
  if ! pid_alive "$DIR/run/slurmctld.pid"; then
    slurmctld
    wait_until 60 slurmctld scontrol ping
  fi
  if ! pid_alive "$DIR/run/slurmd.pid"; then
    slurmd
  fi
  wait_until 90 "the node (idle in sinfo)" sh -c "sinfo -h -N -o %t | grep -qx idle"
}

up() {
  mkdir -p "$DIR"
  install_packages
  write_configs
  start_munge
  start_mariadb
  start_slurm
  say "up: SLURM $(sinfo --version | cut -d' ' -f2), one node; export SLURM_CONF=$SLURM_CONF"
  sinfo
}

stop_pid() {  # stop_pid NAME PIDFILE
  local pidfile=$2 pid
  pid_alive "$pidfile" || return 0
  pid="$(cat "$pidfile")"
  kill "$pid"
  for ((i = 0; i < 120; i++)); do
    kill -0 "$pid" 2>/dev/null || { rm -f "$pidfile"; return 0; }
    sleep 0.25
  done
  say "$1 ($pid) did not stop in 30 s: killing it"
  kill -9 "$pid" 2>/dev/null || true
  rm -f "$pidfile"
}

no_jobs() { [[ -z $(squeue -h -o %i 2>/dev/null) ]]; }

down() {
  [[ -d $DIR ]] || { say "nothing in $DIR"; return; }
  if pid_alive "$DIR/run/slurmctld.pid" && ! no_jobs; then  # jobs would outlive slurmd
    say "cancelling the jobs still queued or running"
    squeue -h -o %i | xargs -r scancel
    wait_until 60 "an empty queue" no_jobs
  fi
  stop_pid slurmd "$DIR/run/slurmd.pid"
  stop_pid slurmctld "$DIR/run/slurmctld.pid"
  stop_pid slurmdbd "$DIR/run/slurmdbd.pid"
  stop_pid mariadbd "$DIR/run/mysqld.pid"
  stop_pid munged "$DIR/run/munged.pid"
  say "down (configs, database and logs stay in $DIR)"
}

status() {
  local name
  for name in munged mysqld slurmdbd slurmctld slurmd; do
    if pid_alive "$DIR/run/$name.pid"; then echo "$name: running"; else echo "$name: stopped"; fi
  done
  sinfo 2>/dev/null || true
}

case "${1:-}" in
  up) up ;;
  down) down ;;
  status) status ;;
  *) echo "usage: $0 up|down|status   (SLURM_LOCAL_DIR=$DIR)" >&2; exit 2 ;;
esac
