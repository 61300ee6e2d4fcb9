"""A throw-away single-node Slurm cluster (munged, slurmctld and slurmd as local processes), for the job-array test."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
COMMANDS = ("sbatch", "scontrol", "squeue", "sinfo", "scancel")


def missing_binaries() -> list[str]:
    """The daemons and commands of Debian's ``slurm-wlm`` and ``munge`` that are not on this machine."""
    found = {name: shutil.which(name) or shutil.which(name, path="/usr/sbin:/sbin") for name in DAEMONS + COMMANDS}
    return [name for name, path in found.items() if path is None]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _daemon(name: str) -> str:
    return shutil.which(name) or shutil.which(name, path="/usr/sbin:/sbin") or name


SLURM_CONF = """\
ClusterName=sb3stabq
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={root}/munge.socket,cred_expire=10
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/slurmctld.pid
SlurmdPidFile={root}/slurmd.pid
SlurmctldLogFile={root}/slurmctld.log
SlurmdLogFile={root}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
JobRequeue=1
ReturnToService=2
MinJobAge=600
KillWait=30
InactiveLimit=0
NodeName={host} NodeAddr=127.0.0.1 CPUs=2 RealMemory=2048 State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


@contextlib.contextmanager
def slurm_cluster(root: Path) -> Iterator[dict[str, str]]:
    """
    Start munged (its own key and socket), slurmctld and slurmd (one node of 2 CPUs on 127.0.0.1) from a minimal
    ``slurm.conf`` in ``root`` (``cred_expire=10``: a requeued job waits 11 s to start again, not Slurm's 121 s);
    yield the environment in which ``sbatch``, ``squeue`` and ``scontrol`` reach them (``SLURM_CONF``); stop them and
    leave their logs in ``root``.
    """
    root.mkdir(parents=True, exist_ok=True)
    root.chmod(0o755)  # munged refuses a socket folder that others may write
    for folder in ("state", "spool"):
        (root / folder).mkdir(exist_ok=True)
    key = root / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o600)
    host = socket.gethostname().split(".")[0]
    conf = root / "slurm.conf"
    conf.write_text(SLURM_CONF.format(host=host, root=root, ctld_port=_free_port(), slurmd_port=_free_port()))
    environment = {**os.environ, "SLURM_CONF": str(conf)}
    daemons: list[subprocess.Popen[bytes]] = []
    try:
        munge = [
            _daemon("munged"), "--foreground", "--force", f"--key-file={key}", f"--socket={root}/munge.socket",
            f"--pid-file={root}/munged.pid", f"--log-file={root}/munged.log", f"--seed-file={root}/munged.seed",
        ]  # fmt: skip
        daemons.append(subprocess.Popen(munge, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT))
        _wait_for(lambda: (root / "munge.socket").exists(), "munged's socket", root)
        daemons.append(_start([_daemon("slurmctld"), "-D", "-i", "-f", str(conf)], root / "slurmctld.out", environment))
        daemons.append(_start([_daemon("slurmd"), "-D", "-N", host, "-f", str(conf)], root / "slurmd.out", environment))
        _wait_for(lambda: _node_state(environment) in ("idle", "mixed"), "the node to be idle", root)
        yield environment
    finally:
        for daemon in reversed(daemons):
            daemon.terminate()
        for daemon in reversed(daemons):
            try:
                daemon.wait(timeout=30)
            except subprocess.TimeoutExpired:
                daemon.kill()


def _start(command: list[str], log: Path, environment: dict[str, str]) -> subprocess.Popen[bytes]:
    with open(log, "wb") as output:
        return subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT, env=environment)


def _node_state(environment: dict[str, str]) -> str:
    done = subprocess.run(["sinfo", "-h", "-o", "%T"], env=environment, capture_output=True, text=True, timeout=30)
    return done.stdout.strip().rstrip("*~#")


def _wait_for(condition, what: str, root: Path, deadline_s: float = 60.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.time() + deadline_s
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.5)
    logs = "\n".join(
        f"--- {log.name}:\n{log.read_text()[-2000:]}" for log in sorted(root.glob("*.log")) + sorted(root.glob("*.out"))
    )
    raise RuntimeError(f"the Slurm test cluster did not come up: no {what} after {deadline_s:.0f} s\n{logs}")
