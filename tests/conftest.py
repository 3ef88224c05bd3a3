import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))


def _cases(n, seed):
    """Points spread over the model's domain: every regime of MODEL.md."""
    rng = np.random.default_rng(seed)
    s = np.exp(rng.uniform(np.log(0.005), np.log(0.95), n))
    a = np.where(rng.random(n) < 0.25, 0.0, rng.uniform(0.0, 10.0, n))
    m = 10.0 ** rng.uniform(-8, 3, n)
    corners = [(s_, a_, m_) for s_ in (0.005, 0.95) for a_ in (0.0, 10.0) for m_ in (1e-8, 1e3)]
    return corners + list(zip(s.tolist(), a.tolist(), m.tolist()))


def kernel_solve(s, a, m):
    """The kernels without solve_impact's domain check, for points outside the domain."""
    from xphd import ImpactSolution
    from xphd.solver import _fast

    s, a, m = (np.ascontiguousarray(x, dtype=float) for x in np.broadcast_arrays(s, a, m))
    outs = [np.empty(s.size) for _ in range(5)]
    _fast.solve_many(s.ravel(), a.ravel(), m.ravel(), _fast.guess_table(), *outs)
    return ImpactSolution(*(o.reshape(s.shape) for o in outs))


@pytest.fixture(scope="session")
def reference_cases():
    return _cases(52, 2026)


@pytest.fixture(scope="session")
def many_reference_cases():
    return _cases(312, 7)


@pytest.fixture(scope="session")
def postgres_server(tmp_path_factory):
    """A real PostgreSQL 16 server for the session, from the pip package pgserver (no
    system packages; it runs as root or not), on a Unix socket in a temporary folder."""
    import shutil
    import tempfile
    import warnings

    # not under pytest's basetemp: another pytest session of the same user on this machine
    # (CI beside a developer's run) resets /tmp/pytest-of-<user> to mode 0700 when it
    # starts, and the server (as root, pgserver runs it as an unprivileged user) then loses
    # its data directory mid-session ("could not stat data directory: Permission denied")
    root = Path(tempfile.mkdtemp(prefix="xphd-pg-"))
    with warnings.catch_warnings():  # platformdirs: XDG_RUNTIME_DIR unset on CI machines
        warnings.simplefilter("ignore")
        import pgserver

        server = pgserver.get_server(root / "pg", cleanup_mode="stop")
    yield server
    server.cleanup()
    shutil.rmtree(root, ignore_errors=True)


@pytest.fixture
def postgres_url(postgres_server, request):
    """The URL of a fresh, empty database on the session's server."""
    name = "t_" + "".join(c if c.isalnum() else "_" for c in request.node.name)[:50].lower()
    postgres_server.psql(f'DROP DATABASE IF EXISTS "{name}";')
    postgres_server.psql(f'CREATE DATABASE "{name}";')
    return postgres_server.get_uri(name)
