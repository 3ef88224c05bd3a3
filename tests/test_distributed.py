"""Beyond one machine: optuna on PostgreSQL (several workers, one killed) and sweeps on
dask.distributed (identical to the serial file)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xarray as xr
from optuna.trial import TrialState

from xphd.cli import main
from xphd.optimize import open_optuna_study, run_study, storage_for
from xphd.study import load_study
from xphd.sweep import dask_compute, run_sweep

import pg_server

ROOT = Path(__file__).resolve().parent.parent
DROP = ROOT / "studies" / "drop-test.toml"


def test_dask_sweep_is_identical_to_serial(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = load_study(DROP)
    serial = run_sweep(study, tmp_path / "serial.h5", progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        parallel = run_sweep(study, tmp_path / "dask.h5", progress=False,
                             compute=dask_compute(client, in_flight=3))
    a = xr.open_dataset(serial["path"], engine="h5netcdf")
    b = xr.open_dataset(parallel["path"], engine="h5netcdf")
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    assert a.attrs["study_hash"] == b.attrs["study_hash"]
    a.close(), b.close()


def test_cli_workers_and_bad_scheduler(tmp_path, capsys):
    assert main(["sweep", str(DROP), "--out", str(tmp_path / "s.h5"), "--workers", "2",
                 "--quiet"]) == 0
    assert main(["sweep", str(DROP), "--out", str(tmp_path / "t.h5"), "--scheduler",
                 "tcp://127.0.0.1:9", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot connect" in err[-1]


@pytest.fixture(scope="module")
def postgres():
    bin_dir = pg_server.find_or_install()
    if bin_dir is None:
        if os.environ.get("CI"):
            pytest.fail("PostgreSQL server programs missing and could not be installed")
        pytest.skip("PostgreSQL server programs not found and cannot be installed here")
    server = pg_server.PostgresServer(bin_dir).start()
    yield server
    server.stop()


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Heartbeat of storage:UserWarning")
def test_workers_share_a_postgres_study(postgres, tmp_path):
    study = load_study(DROP)
    target = 400
    storage = storage_for(tmp_path, postgres.url)
    opt = open_optuna_study(study, storage)
    # a worker that died holding RUNNING trials (its heartbeat stops): they must be
    # failed by the heartbeat check, retried, and not lost
    dead = [opt.ask() for _ in range(2)]
    for t in dead:
        t.set_user_attr("source", "search")
        storage.record_heartbeat(t._trial_id)

    def worker(i):
        return subprocess.Popen(
            [sys.executable, "-m", "xphd.cli", "run", str(DROP), "--storage", postgres.url,
             "--trials", str(target), "--out", str(tmp_path / f"w{i}"), "--quiet"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    procs = [worker(i) for i in range(3)]
    deadline = time.time() + 120
    while time.time() < deadline:  # kill one worker mid-run
        done = [t for t in opt.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
        if len(done) >= 60:
            break
        time.sleep(0.1)
    procs[0].send_signal(signal.SIGKILL)
    for p in procs[1:]:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    procs[0].wait()
    trials = opt.get_trials(deepcopy=False)
    search = [t for t in trials if t.user_attrs.get("source") == "search"]
    complete = [t for t in search if t.state == TrialState.COMPLETE]
    assert len(complete) == target  # the global budget, not 3 times it
    assert len({t.number for t in trials}) == len(trials)
    assert not [t for t in trials if t.state == TrialState.RUNNING]
    failed_dead = [t for t in trials if t.number in {d.number for d in dead}]
    assert all(t.state == TrialState.FAIL for t in failed_dead)
    retried = [t for t in trials if "failed_trial" in t.system_attrs]
    assert len(retried) >= 2
    # the best design agrees with a serial run on the default storage
    serial = run_study(study, out_dir=tmp_path / "serial", trials=target, progress=False)
    best = min(t.value for t in trials if t.state == TrialState.COMPLETE
               and all(c <= 0 for c in t.constraints.values()))
    assert abs(best - __import__("math").log(serial["outputs"]["peak_force"]["value"])) < 1e-4
