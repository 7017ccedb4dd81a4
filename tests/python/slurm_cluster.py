"""A one-node SLURM on this machine for the tests: munged, slurmctld and slurmd from Debian's
packages, configured for localhost in a temporary folder, started and stopped by the test."""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

DAEMONS = {"munged": "munge", "slurmctld": "slurmctld", "slurmd": "slurmd", "sbatch": "slurm-client"}


def missing() -> list[str]:
    """Debian packages whose programs are not on this machine."""
    return sorted({pkg for exe, pkg in DAEMONS.items() if not shutil.which(exe, path="/usr/sbin:/usr/bin:/sbin:/bin")})


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LocalSlurm:
    """``with LocalSlurm(tmp) as c:`` runs a cluster whose commands see ``c.env``."""

    def __init__(self, root: Path, cpus: int = 2):
        self.root, self.cpus = root, cpus
        self.env = dict(os.environ, SLURM_CONF=str(root / "slurm.conf"))

    def _write_config(self) -> None:
        r = self.root
        for d in ("state", "spool"):
            (r / d).mkdir(parents=True, exist_ok=True)
        key = r / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o400)
        ctl, d = _free_port(), _free_port()
        (r / "slurm.conf").write_text(f"""ClusterName=drummixtest
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={r}/munge.sock
CredType=cred/munge
SlurmctldPort={ctl}
SlurmdPort={d}
StateSaveLocation={r}/state
SlurmdSpoolDir={r}/spool
SlurmctldPidFile={r}/slurmctld.pid
SlurmdPidFile={r}/slurmd.pid
SlurmctldLogFile={r}/slurmctld.log
SlurmdLogFile={r}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
KillWait=5
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs={self.cpus} State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
""")

    def run(self, *cmd: str, check: bool = True) -> subprocess.CompletedProcess:
        return subprocess.run(list(cmd), env=self.env, capture_output=True, text=True, check=check, timeout=60)

    def __enter__(self) -> "LocalSlurm":
        self._write_config()
        r = self.root
        self.run("munged", "--force", f"--socket={r}/munge.sock", f"--key-file={r}/munge.key", f"--log-file={r}/munged.log",
                 f"--pid-file={r}/munged.pid", f"--seed-file={r}/munged.seed")
        self.run("slurmctld", "-i")
        self.run("slurmd", "-N", "localhost")
        deadline = time.time() + 60
        while time.time() < deadline:
            out = self.run("sinfo", "-h", "-o", "%T", check=False).stdout.strip()
            if out == "idle":
                return self
            time.sleep(0.5)
        self.__exit__(None, None, None)
        raise RuntimeError(f"the test SLURM did not come up: sinfo says {out!r}; see {r}/slurmctld.log, {r}/slurmd.log")

    def __exit__(self, *exc) -> None:
        self.run("scancel", "--user=root", check=False)
        self.run("scontrol", "shutdown", check=False)
        for pid_file in ("slurmd.pid", "slurmctld.pid"):
            self._stop(self.root / pid_file)
        self.run("munged", "--stop", f"--socket={self.root}/munge.sock", check=False)

    @staticmethod
    def _stop(pid_file: Path) -> None:
        deadline = time.time() + 20
        while pid_file.exists() and time.time() < deadline:
            try:
                os.kill(int(pid_file.read_text().strip()), 0)
            except (OSError, ValueError):
                return
            time.sleep(0.2)
        if pid_file.exists():
            try:
                os.kill(int(pid_file.read_text().strip()), 9)
            except (OSError, ValueError):
                pass
