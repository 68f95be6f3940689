#!/usr/bin/env bash
# Starts a single-node Slurm (munged, slurmctld, slurmd) on this machine for the CI test of
# `lisar batch --slurm`. Idempotent (a running, responsive Slurm is left alone), quick, and it
# never hangs: every wait is bounded. Needs root and Debian's munge, slurmctld, slurmd and
# slurm-client (scripts/install-deps.sh). Exit 0 when a node is up; non-zero (with the reason)
# otherwise, so the caller can carry on and the Slurm test skips.
# Usage: sudo scripts/slurm-start.sh
set -uo pipefail

say() { echo "slurm-start: $*" >&2; }
for tool in munged slurmctld slurmd sinfo scontrol; do
  command -v "$tool" >/dev/null 2>&1 || { say "$tool not installed; skipping"; exit 2; }
done
if [ "$(id -u)" != 0 ]; then say "needs root; skipping"; exit 2; fi

node_up() {  # a node answering and in a usable state
  local state
  state=$(timeout 5 sinfo -h -N -o '%t' 2>/dev/null | head -n1) || return 1
  case "$state" in idle*|mix*|alloc*|comp*) return 0 ;; *) return 1 ;; esac
}
if node_up; then say "Slurm already running"; exit 0; fi

# munge: the authentication both daemons need.
mkdir -p /run/munge /var/lib/munge /var/log/munge
chown munge:munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
chmod 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
fi
chown munge:munge /etc/munge/munge.key && chmod 0400 /etc/munge/munge.key
if ! timeout 5 munge -n </dev/null >/dev/null 2>&1; then
  timeout 10 runuser -u munge -- /usr/sbin/munged || say "munged did not start"
  for _ in $(seq 1 20); do timeout 2 munge -n </dev/null >/dev/null 2>&1 && break; sleep 0.25; done
fi
timeout 5 munge -n </dev/null | timeout 5 unmunge >/dev/null 2>&1 || { say "munge does not work"; exit 3; }

# slurm.conf for this one machine (the real host name, its CPUs and memory).
host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/slurm
conf=/etc/slurm/slurm.conf
cat >"$conf.tmp" <<EOF
# Written by lisar scripts/slurm-start.sh: a single-node cluster for CI.
ClusterName=lisar-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=$((mem_mb / cpus))
ReturnToService=2
SchedulerType=sched/backfill
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
mv "$conf.tmp" "$conf"

# Restart the daemons with this configuration (old ones, if any, by their pid files).
for pidfile in /run/slurm/slurmd.pid /run/slurm/slurmctld.pid; do
  if [ -s "$pidfile" ]; then kill "$(cat "$pidfile")" 2>/dev/null || true; fi
done
sleep 0.5
timeout 20 slurmctld || { say "slurmctld did not start (see /var/log/slurm/slurmctld.log)"; exit 4; }
for _ in $(seq 1 40); do timeout 3 scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.25; done
timeout 20 slurmd || { say "slurmd did not start (see /var/log/slurm/slurmd.log)"; exit 4; }
for _ in $(seq 1 60); do
  if node_up; then say "Slurm up: node $host, $cpus CPUs, partition ci"; exit 0; fi
  # A node that was down from an earlier run comes back explicitly.
  timeout 5 scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
  sleep 0.5
done
say "no node came up in 30 s (see /var/log/slurm/)"
exit 5
