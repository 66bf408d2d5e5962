#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine, for the workflow's cluster tests
# (tests/workflow/test_slurm.py, `pytest -m slurm`) and for trying workflow/profiles/slurm.
# Debian bookworm, as root, no systemd: munged, MariaDB, slurmdbd, slurmctld and slurmd run in
# the foreground under setsid, each with its PID recorded under $BASE/run, and are stopped by
# those PIDs only (TERM, KILL after 30 s). Every subcommand is idempotent.
#
#   workflow/cluster/slurm_local.sh [all|install|config|start|test|stop|clean|status]
#     install   apt packages (slurm-wlm, munge, slurmdbd, mariadb-server) if missing
#     config    write slurm.conf and slurmdbd.conf under $BASE (start does it when needed)
#     start     start the daemons; returns once the node is idle and the cluster is registered
#     test      smoke test: sinfo, srun, sbatch with a nested srun, sacct
#     stop      cancel the jobs, stop the daemons, remove the /etc/slurm/slurm.conf link
#     clean     stop, then delete everything under $BASE
#     status    which daemons run
#     all       install, start, test, stop (default); exit 0 only if every test passed
#
# The Python side (snakemake and snakemake-executor-plugin-slurm) is the project's `slurm`
# extra: pip install -e ".[slurm]".
#
# Environment (all optional):
#   BASE=/tmp/tabletdem-slurm   config, state, logs, munge key and database live here; the only
#                               file outside is the symlink /etc/slurm/slurm.conf -> $BASE/etc/
#   DB_PORT=3306                MariaDB port, on 127.0.0.1 only
# Ports 6817-6819 (slurmctld, slurmd, slurmdbd) must be free on 127.0.0.1.
#
# Why it is done this way:
# - slurm.conf must be at /etc/slurm/slurm.conf: the executor's job step deletes every SLURM_*
#   variable (SLURM_CONF too) before its nested srun, which then only finds the compiled-in path.
# - Accounting (slurmdbd + MariaDB): the plugin asks sacct for job states and failure reasons;
#   with accounting_storage/none sacct exits 1, and the plugin waits forever, deaf to SIGTERM
#   (callers: `timeout -s INT -k 30 ...` around snakemake).
# - slurmctld talks to slurmdbd over munge: AccountingStoragePass is the munge socket.
set -euo pipefail

BASE=${BASE:-/tmp/tabletdem-slurm}
DB_PORT=${DB_PORT:-3306}
DB_PASS=tabletdem-local-ci # throw-away database on 127.0.0.1
MSOCK=$BASE/munge/run/munge.socket
SYS_CONF=/etc/slurm/slurm.conf
CLUSTER=tabletdem
HOST=$(hostname -s)
DAEMONS=(munged mariadbd slurmdbd slurmctld slurmd) # start order; stop is the reverse
PASSED=0
FAILED=0

log() { echo "[slurm_local $(date +%T)] $*"; }
die() {
    echo "[slurm_local $(date +%T)] error: $*" >&2
    exit 1
}
pass() {
    PASSED=$((PASSED + 1))
    log "PASS: $*"
}
fail() {
    FAILED=$((FAILED + 1))
    log "FAIL: $*"
}

# wait_for SECONDS WHAT CMD...: run CMD every 0.5 s until it succeeds, at most SECONDS
wait_for() {
    local n=$(($1 * 2)) what=$2
    shift 2
    while ((n-- > 0)); do
        "$@" >/dev/null 2>&1 && return 0
        sleep 0.5
    done
    die "timed out waiting for $what"
}

# ------------------------------------------------------------------ daemons, by recorded PID
pidfile() { echo "$BASE/run/$1.pid"; }
running() { # running NAME: the recorded PID is alive and is that daemon (/proc/PID/comm)
    local f p
    f=$(pidfile "$1")
    [[ -s $f ]] || return 1
    p=$(<"$f")
    # alive (not a zombie left by a killed session) and that daemon
    [[ -d /proc/$p && $(cat "/proc/$p/comm" 2>/dev/null) == "$1" ]] || return 1
    [[ $(awk '{print $3}' "/proc/$p/stat" 2>/dev/null) != Z ]]
}
launch() { # launch NAME CMD...: CMD runs the daemon in the foreground; detach it, record its PID
    local name=$1
    shift
    if running "$name"; then
        log "$name already running (pid $(<"$(pidfile "$name")"))"
        return
    fi
    setsid "$@" </dev/null >"$BASE/log/$name.out" 2>&1 &
    echo $! >"$(pidfile "$name")"
    log "started $name (pid $!)"
}
halt() {
    local name=$1 f p
    f=$(pidfile "$name")
    if running "$name"; then
        p=$(<"$f")
        kill -TERM "$p" 2>/dev/null || true
        for _ in $(seq 60); do
            [[ -d /proc/$p ]] || break
            sleep 0.5
        done
        if [[ -d /proc/$p ]]; then
            log "$name (pid $p) ignored TERM; KILL"
            kill -KILL "$p" 2>/dev/null || true
        fi
        log "stopped $name (pid $p)"
    fi
    rm -f "$f"
}

halt_all() { # every recorded daemon, in the reverse of the start order
    local i
    for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do halt "${DAEMONS[i]}"; done
}

link_conf() {
    [[ -e $SYS_CONF && ! -L $SYS_CONF ]] && die "$SYS_CONF is a real file; not replacing it"
    mkdir -p "$(dirname "$SYS_CONF")"
    ln -sfn "$BASE/etc/slurm.conf" "$SYS_CONF"
}

# ------------------------------------------------------------------ subcommands
do_install() {
    local p missing=()
    for p in slurm-wlm munge slurmdbd mariadb-server; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
    done
    if ((${#missing[@]})); then
        [[ $(id -u) == 0 ]] || die "installing ${missing[*]} needs root"
        log "apt-get install ${missing[*]}"
        apt-get update -qq
        # no systemd, policy-rc.d: the packages install without starting a service
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -o DPkg::Lock::Timeout=900 \
            "${missing[@]}" >"$BASE/log/apt.log" 2>&1 || die "apt-get failed, see $BASE/log/apt.log"
    fi
    log "installed: $(slurmctld -V), $(munged -V | awk '{print $1}'), $(mariadbd --version | awk '{print $3}')"
}

do_config() {
    mkdir -p "$BASE"/{etc,state/ctld,state/d,munge/key,munge/run}
    chmod 755 "$BASE/munge" "$BASE/munge/run" # munged: socket folder world-executable,
    chmod 700 "$BASE/munge/key"                # key folder private
    [[ -s $BASE/munge/key/munge.key ]] || mungekey --create --keyfile="$BASE/munge/key/munge.key"
    # the node as slurmd sees the hardware, RealMemory lowered 5% so that a slightly smaller
    # reading never drains the node
    local node
    node=$(slurmd -C | head -1 | awk '{for (i = 1; i <= NF; i++) if ($i ~ /^RealMemory=/) {
        split($i, a, "="); $i = "RealMemory=" int(a[2] * 0.95)}; print}')
    cat >"$BASE/etc/slurm.conf" <<EOF
# written by workflow/cluster/slurm_local.sh
ClusterName=$CLUSTER
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MSOCK
StateSaveLocation=$BASE/state/ctld
SlurmdSpoolDir=$BASE/state/d
SlurmctldPidFile=$BASE/run/slurmctld.dpid
SlurmdPidFile=$BASE/run/slurmd.dpid
SlurmctldLogFile=$BASE/log/slurmctld.log
SlurmdLogFile=$BASE/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MailProg=/bin/true
MpiDefault=none
SwitchType=switch/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=6819
AccountingStoragePass=$MSOCK
JobAcctGatherType=jobacct_gather/linux
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=300
SlurmctldDebug=info
SlurmdDebug=info
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    cat >"$BASE/etc/slurmdbd.conf" <<EOF
AuthType=auth/munge
AuthInfo=socket=$MSOCK
DbdHost=localhost
DbdPort=6819
SlurmUser=root
LogFile=$BASE/log/slurmdbd.log
PidFile=$BASE/run/slurmdbd.dpid
DebugLevel=info
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DB_PORT
StorageUser=slurm
StoragePass=$DB_PASS
StorageLoc=slurm_acct_db
EOF
    chmod 600 "$BASE/etc/slurmdbd.conf" # slurmdbd refuses a readable one
    link_conf
    log "config written under $BASE/etc; node: $node"
}

do_start() {
    [[ $(id -u) == 0 ]] || die "the daemons run as root"
    command -v slurmctld >/dev/null || die "SLURM is not installed; run: $0 install"
    if running slurmctld; then
        link_conf
    else
        # A throwaway cluster: a cold start forgets the jobs, node states and accounting of an
        # earlier run. A killed session leaves "running" jobs whose steps are gone (they keep the
        # node busy), and job ids restart at 1, so old records in the database would answer
        # sacct for the new jobs.
        halt_all
        rm -rf "$BASE/state" "$BASE/mysql"
        do_config
    fi
    launch munged munged -F --socket="$MSOCK" --key-file="$BASE/munge/key/munge.key" \
        --seed-file="$BASE/munge/key/munged.seed" --pid-file="$BASE/munge/run/munged.pid" \
        --log-file="$BASE/log/munged.log"
    wait_for 20 munged bash -c "munge -S '$MSOCK' -n | unmunge -S '$MSOCK'"

    local sock=$BASE/mysql/mysqld.sock
    if [[ ! -d $BASE/mysql/data/mysql ]]; then
        mkdir -p "$BASE/mysql"
        mariadb-install-db --no-defaults --user=root --datadir="$BASE/mysql/data" \
            --auth-root-authentication-method=socket --skip-test-db >"$BASE/log/mariadb-install.log" 2>&1
    fi
    launch mariadbd mariadbd --no-defaults --user=root --datadir="$BASE/mysql/data" --socket="$sock" \
        --pid-file="$BASE/mysql/mysqld.pid" --bind-address=127.0.0.1 --port="$DB_PORT" \
        --log-error="$BASE/log/mariadb.log" --innodb-buffer-pool-size=128M
    wait_for 60 mariadbd mariadb-admin --no-defaults -S "$sock" ping
    mariadb --no-defaults -S "$sock" -u root -e "
        CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$DB_PASS';
        CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
        GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
        GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';"
    # slurmdbd reads the slurmdbd.conf beside $SLURM_CONF
    launch slurmdbd env SLURM_CONF="$BASE/etc/slurm.conf" slurmdbd -D
    wait_for 60 slurmdbd sacctmgr -n list cluster

    launch slurmctld slurmctld -D -i
    wait_for 60 slurmctld scontrol ping
    launch slurmd slurmd -D
    # Wait for the node to be idle. A node that registered but came up down or drained (stale
    # state, a short memory reading) is returned to service once.
    local st n=240 resumed=
    while ((n-- > 0)); do
        st=$(sinfo -h -n "$HOST" -o %t 2>/dev/null) || st=
        [[ $st == idle ]] && break
        if [[ -z $resumed && ($st == down* || $st == drain* || $st == drng*) ]]; then
            log "node $HOST is $st ($(sinfo -h -n "$HOST" -o %E)); resuming it"
            scontrol update NodeName="$HOST" State=RESUME || true
            resumed=1
        fi
        sleep 0.5
    done
    if [[ $st != idle ]]; then
        log "node state: ${st:-unknown} ($(sinfo -h -n "$HOST" -o %E 2>&1))"
        scontrol show node "$HOST" >&2 || true
        squeue >&2 || true
        log "last lines of slurmctld.log:"
        tail -n 25 "$BASE/log/slurmctld.log" >&2 || true
        log "last lines of slurmd.log:"
        tail -n 25 "$BASE/log/slurmd.log" >&2 || true
        die "timed out waiting for node $HOST idle (120 s)"
    fi
    registered() { sacctmgr -n -P list cluster format=cluster,controlhost | grep -q "^$CLUSTER|."; }
    wait_for 60 "cluster $CLUSTER registered in slurmdbd" registered
    sinfo
}

do_test() {
    local job out
    [[ $(sinfo -h -n "$HOST" -o %t) == idle ]] && pass "node $HOST idle" || fail "node $HOST not idle"
    [[ $(timeout 60 srun -N1 -n1 hostname 2>&1) == "$(hostname)" ]] && pass "srun hostname" || fail "srun"
    mkdir -p "$BASE/test"
    out=$BASE/test/job.out
    rm -f "$out"
    job=$(sbatch --parsable -J slurm_local_test -o "$out" --wrap "srun hostname")
    completed() { sacct -X -n -P -j "$job" -o State | grep -q COMPLETED; }
    if (wait_for 60 "job $job in sacct" completed) && grep -qx "$(hostname)" "$out"; then
        pass "sbatch job $job with a nested srun: COMPLETED in sacct"
    else
        fail "sbatch job $job"
    fi
    echo "slurm_local: $PASSED passed, $FAILED failed"
    ((FAILED == 0))
}

do_stop() {
    if running slurmctld; then
        scancel --full -u "$(id -un)" 2>/dev/null || true
        queue_empty() { [[ -z $(squeue -h -t R,PD,CG 2>/dev/null) ]]; }
        (wait_for 30 "jobs to end" queue_empty) || log "jobs still in the queue; stopping anyway"
    fi
    halt_all
    if [[ -L $SYS_CONF && $(readlink "$SYS_CONF") == "$BASE/etc/slurm.conf" ]]; then rm -f "$SYS_CONF"; fi
    log "stopped"
}

do_status() {
    local d
    for d in "${DAEMONS[@]}"; do
        if running "$d"; then echo "$d running (pid $(<"$(pidfile "$d")"))"; else echo "$d not running"; fi
    done
}

mkdir -p "$BASE/run" "$BASE/log"
T0=$(date +%s)
case ${1:-all} in
install) do_install ;;
config) do_config ;;
start) do_start ;;
test) do_test ;;
stop) do_stop ;;
status) do_status ;;
clean)
    do_stop
    rm -rf "${BASE:?}"/{etc,log,run,state,munge,mysql,test}
    log "removed $BASE/*"
    ;;
all)
    trap do_stop EXIT
    do_install
    do_start
    do_test
    ;;
*) die "usage: $0 [all|install|config|start|test|stop|clean|status]" ;;
esac
[[ ${1:-all} == status ]] || log "${1:-all} took $(($(date +%s) - T0)) s"
