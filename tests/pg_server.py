"""A throwaway PostgreSQL server on loopback for the tests (started and stopped by them).

Finds Debian's server programs (not on PATH there), installs them with apt-get when
missing and allowed, and runs the server as an unprivileged user when the tests run as
root (initdb refuses root).
"""
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path


def _bin_dir():
    for candidate in [os.path.dirname(shutil.which("initdb") or "")] + sorted(
            glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if candidate and all(os.path.exists(os.path.join(candidate, p))
                             for p in ("initdb", "pg_ctl", "postgres")):
            return candidate
    return None


def find_or_install():
    """The folder of initdb/pg_ctl/postgres, installing Debian's postgresql if needed."""
    found = _bin_dir()
    if found or os.geteuid() != 0 or not shutil.which("apt-get"):
        return found
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "postgresql"]):
        try:
            subprocess.run(cmd, env=env, check=True, capture_output=True, timeout=900)
        except (subprocess.SubprocessError, OSError):
            return None
    return _bin_dir()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PostgresServer:
    def __init__(self, bin_dir):
        self.bin = Path(bin_dir)
        self.root = Path(tempfile.mkdtemp(prefix="xphd-pg-"))
        self.data = self.root / "data"
        self.port = _free_port()
        self.user = "nobody" if os.geteuid() == 0 else None

    def _run(self, *args):
        cmd = [str(a) for a in args]
        if self.user:
            cmd = ["runuser", "-u", self.user, "--"] + cmd
        return subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=120)

    def start(self):
        os.chmod(self.root, 0o755)
        if self.user:
            shutil.chown(self.root, self.user)
        self._run(self.bin / "initdb", "-D", self.data, "-A", "trust", "-U", "xphd",
                  "--no-sync")
        opts = (f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 "
                "-c fsync=off -c max_connections=100")
        self._run(self.bin / "pg_ctl", "-D", self.data, "-o", opts, "-l",
                  self.root / "log.txt", "-w", "-t", "60", "start")
        return self

    @property
    def url(self):
        return f"postgresql://xphd@127.0.0.1:{self.port}/postgres"

    def stop(self):
        try:
            self._run(self.bin / "pg_ctl", "-D", self.data, "-m", "immediate", "-w", "stop")
        except subprocess.SubprocessError:
            pass
        time.sleep(0.2)
        shutil.rmtree(self.root, ignore_errors=True)
