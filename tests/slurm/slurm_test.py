#!/usr/bin/env python3
"""`kinrepair batch --slurm` on a real one-node Slurm cluster started here (docs/batch.md, "Slurm").

usage: slurm_test.py KINREPAIR WORKDIR DATA_DIR

Starts munged (its own key, socket, pid and log in a temporary folder), slurmctld and slurmd from a
slurm.conf generated there (SLURM_CONF for every command), repairs the real takes locally, submits
the same batch as an array job with a dependent summary job, kills one array task in the middle of
its take, lets the summary job say it is pending, submits again, and checks every output against the
local run (bit for bit but for the repair's timings) and the summary against the takes' reports. The
daemons are always stopped. Exit 77 with "skipped: <why>" when Slurm or munge is not installed, this
is not root, or the daemons cannot be started.
"""
import atexit
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "batch"))
from batch_testlib import check, check_summary, compare_take_outputs, fail, no_partial_files, read, run  # noqa: E402

CLI, WORK, DATA = os.path.realpath(sys.argv[1]), sys.argv[2], sys.argv[3]
TAKES = ("takes/cmu-135_02/135_02.c3d", "takes/cmu-01_01/01_01.c3d", "takes/hdm05-dg/HDM_dg_06-03_03_120.c3d")
NAMES = ["135_02", "01_01", "HDM_dg_06-03_03_120"]


def skip(why):
    print("skipped: " + why)
    sys.exit(77)


def free_ports(n):
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


class Cluster:
    """munged + slurmctld + slurmd in a temporary folder; stop() always runs (atexit, signals)."""

    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="kinrepair-slurm-")
        os.chmod(self.dir, 0o755)  # munged wants its socket's folders searchable by all
        self.env = dict(os.environ, SLURM_CONF=os.path.join(self.dir, "slurm.conf"))
        self.munge_pid = None
        self.started = False
        atexit.register(self.stop)
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(sig, lambda *_: sys.exit(1))

    def path(self, *p):
        return os.path.join(self.dir, *p)

    def log_tail(self, name, lines=15):
        try:
            return "\n".join(read(self.path(name), "r").splitlines()[-lines:])
        except OSError:
            return "(no {})".format(name)

    def start(self):
        d = self.path
        for sub in ("munge", "state", "spool", "log"):
            os.makedirs(d(sub))
        os.chmod(d("munge"), 0o755)
        p = run(["mungekey", "--create", "--keyfile=" + d("munge", "munge.key")])
        if p.returncode != 0:
            skip("mungekey cannot make a key: " + p.stderr.strip())
        os.chmod(d("munge", "munge.key"), 0o400)
        p = run(["munged", "--force", "--socket=" + d("munge", "socket"), "--key-file=" + d("munge", "munge.key"),
                 "--pid-file=" + d("munge", "pid"), "--log-file=" + d("munge", "log"), "--seed-file=" + d("munge", "seed")])
        if p.returncode != 0:
            skip("munged does not start: {}\n{}".format(p.stderr.strip(), self.log_tail("munge/log")))
        self.munge_pid = int(read(d("munge", "pid"), "r").strip())
        host = socket.gethostname().split(".")[0]
        ctld_port, d_port = free_ports(2)
        with open(d("slurm.conf"), "w") as f:
            f.write("\n".join([
                "ClusterName=kinrepairtest",
                "SlurmctldHost=" + host,
                "SlurmctldPort={}".format(ctld_port),
                "SlurmdPort={}".format(d_port),
                "SlurmUser=root",
                "SlurmdUser=root",
                "AuthType=auth/munge",
                "CredType=cred/munge",
                "AuthInfo=socket=" + d("munge", "socket"),
                "StateSaveLocation=" + d("state"),
                "SlurmdSpoolDir=" + d("spool"),
                "SlurmctldPidFile=" + d("slurmctld.pid"),
                "SlurmdPidFile=" + d("slurmd.pid"),
                "SlurmctldLogFile=" + d("log", "slurmctld.log"),
                "SlurmdLogFile=" + d("log", "slurmd.log"),
                "ProctrackType=proctrack/linuxproc",
                "TaskPlugin=task/none",
                "JobAcctGatherType=jobacct_gather/none",
                "AccountingStorageType=accounting_storage/none",
                "SelectType=select/cons_tres",
                "SelectTypeParameters=CR_Core",
                "MpiDefault=none",
                "ReturnToService=2",
                "NodeName={} CPUs=2 State=UNKNOWN".format(host),
                "PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
                ""]))
        self.started = True
        for daemon in ("slurmctld", "slurmd"):
            p = run([daemon], env=self.env)
            if p.returncode != 0:
                skip("{} does not start: {}\n{}".format(daemon, p.stderr.strip(), self.log_tail("log/" + daemon + ".log")))
        end = time.time() + 60
        while time.time() < end:
            p = run(["sinfo", "-h", "-o", "%T"], env=self.env)
            if p.returncode == 0 and p.stdout.strip() == "idle":
                return
            time.sleep(0.5)
        skip("the node did not become idle in 60 s (sinfo: {})\nslurmctld:\n{}\nslurmd:\n{}".format(
            p.stdout.strip() or p.stderr.strip(), self.log_tail("log/slurmctld.log"), self.log_tail("log/slurmd.log")))

    def stop(self):
        if self.started:
            self.started = False
            run(["scontrol", "shutdown"], env=self.env)  # slurmctld and slurmd
            for pidfile in ("slurmctld.pid", "slurmd.pid"):
                end = time.time() + 15
                while time.time() < end and os.path.exists(self.path(pidfile)):
                    time.sleep(0.2)
                try:  # still there after 15 s: ended by signal (if the pid is still that daemon's)
                    pid = int(read(self.path(pidfile), "r"))
                    if read("/proc/{}/comm".format(pid), "r").strip() == pidfile.split(".")[0]:
                        os.kill(pid, signal.SIGKILL)
                except (OSError, ValueError):
                    pass
        if self.munge_pid:
            try:
                if read("/proc/{}/comm".format(self.munge_pid), "r").strip() == "munged":
                    os.kill(self.munge_pid, signal.SIGTERM)
            except OSError:
                pass
            self.munge_pid = None
        shutil.rmtree(self.dir, ignore_errors=True)

    def squeue(self, *args):
        return run(["squeue", "-h"] + list(args), env=self.env).stdout

    def wait_gone(self, job_ids, timeout):
        end = time.time() + timeout
        while time.time() < end:
            if not self.squeue("-j", ",".join(job_ids), "-o", "%i").strip():
                return
            time.sleep(0.5)
        fail("jobs {} still queued after {} s:\n{}".format(job_ids, timeout, self.squeue()))

    def submit(self, submit_sh):
        p = run(["sh", submit_sh], env=self.env, expect=0)
        return p.stdout.split()


def main():
    missing = [b for b in ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scontrol", "scancel")
               if shutil.which(b) is None]
    if missing:
        skip("not installed: {} (Debian: apt-get install --no-install-recommends slurm-wlm munge)".format(", ".join(missing)))
    if os.geteuid() != 0:
        skip("slurmd and slurmctld run as root here (SlurmUser=root) and this is not root")
    if not os.path.isdir(os.path.join(DATA, "takes")):
        skip("no real data at " + DATA)
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK)
    manifest = os.path.join(WORK, "takes.txt")
    with open(manifest, "w") as f:
        f.write("".join(os.path.join(DATA, t) + "\n" for t in TAKES))

    cluster = Cluster()
    cluster.start()
    print("slurm up in " + cluster.dir)

    t0 = time.time()
    local = os.path.join(WORK, "local")
    run([CLI, "batch", manifest, "--out-dir", local, "-j", "2"], expect=0)
    print("local run: {:.1f} s".format(time.time() - t0))

    out = os.path.join(WORK, "slurm")
    run([CLI, "batch", manifest, "--out-dir", out, "--slurm", "--shards", "3", "--cpus-per-task", "1",
         "--sbatch=--partition=debug"], expect=0)
    submit = os.path.join(out, "slurm", "submit.sh")
    # Shard 0 holds the longest take (135_02): its task is killed in the middle of the take.
    check("135_02.c3d" in read(os.path.join(out, "slurm", "shard-000.csv"), "r"), "shard 0 is not the longest take")
    t0 = time.time()
    array, merge = cluster.submit(submit)
    state = os.path.join(out, ".kinrepair-batch")
    end = time.time() + 120
    while not os.path.exists(os.path.join(state, "135_02.log")):
        if time.time() > end:
            fail("array task 0 did not start its take in 120 s:\n" + cluster.squeue())
        time.sleep(0.1)
    time.sleep(1.0)
    check(not os.path.exists(os.path.join(state, "135_02.record.json")), "task 0 ended before it could be killed")
    run(["scancel", "{}_0".format(array)], env=cluster.env, expect=0)
    cluster.wait_gone([array, merge], 600)
    print("first submission (task 0 killed): {:.1f} s".format(time.time() - t0))
    no_partial_files(out)
    check_summary(out, NAMES, {"135_02": "pending"})

    t0 = time.time()
    array2, merge2 = cluster.submit(submit)
    cluster.wait_gone([array2, merge2], 600)
    print("second submission: {:.1f} s".format(time.time() - t0))
    logs = "".join(read(os.path.join(out, "slurm", "logs", f), "r") for f in sorted(os.listdir(os.path.join(out, "slurm", "logs")))
                   if f.startswith("array-{}_".format(array2)))
    check(logs.count("0 repaired, 1 up to date") == 2, "the second submission did not skip the two done takes:\n" + logs)
    no_partial_files(out)
    compare_take_outputs(local, out, NAMES)
    check_summary(out, NAMES)
    s_local, s_out = json.loads(read(os.path.join(local, "summary.json"))), json.loads(read(os.path.join(out, "summary.json")))
    for a, b in zip(s_local["takes"], s_out["takes"]):
        a.pop("seconds")
        b.pop("seconds")
    check(s_local["takes"] == s_out["takes"], "the cluster's summary differs from the local one beyond the timings")
    cluster.stop()
    print("passed: the cluster's outputs equal the local run's")


if __name__ == "__main__":
    main()
