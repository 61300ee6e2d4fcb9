"""A throw-away PostgreSQL server on a loopback port, for the Optuna storage tests."""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator


def server_binaries() -> str | None:
    """The folder holding ``initdb`` and ``pg_ctl`` (Debian: /usr/lib/postgresql/<version>/bin), if any."""
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True)
    if shutil.which("initdb") and shutil.which("pg_ctl"):
        candidates.insert(0, os.path.dirname(os.path.realpath(shutil.which("initdb") or "")))
    return next((c for c in candidates if os.path.exists(os.path.join(c, "pg_ctl"))), None)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def postgres_server(bin_dir: str) -> Iterator[str]:
    """Run ``initdb`` and ``pg_ctl start`` in a temporary folder; yield the database URL; stop and delete it."""
    as_user: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root
        as_user = ["runuser", "-u", "postgres", "--"]
    root = tempfile.mkdtemp(prefix="sb3_stabq_pg_")
    data = os.path.join(root, "data")
    if as_user:
        shutil.chown(root, "postgres")
    port = _free_port()
    run = {"check": True, "capture_output": True, "timeout": 120}
    try:
        subprocess.run([*as_user, f"{bin_dir}/initdb", "-D", data, "-U", "postgres", "--auth=trust"], **run)
        options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1"
        subprocess.run([*as_user, f"{bin_dir}/pg_ctl", "-D", data, "-o", options, "-l", f"{root}/log", "-w", "start"], **run)
        yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            [*as_user, f"{bin_dir}/pg_ctl", "-D", data, "-m", "fast", "-w", "stop"], capture_output=True, timeout=60
        )
        time.sleep(0.1)
        shutil.rmtree(root, ignore_errors=True)
