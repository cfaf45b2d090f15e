"""A sweep that cannot go on says so in one line: a worker that dies, a cluster without workers;
Ctrl-C is the sweep's to handle, not each worker's."""

import os
import signal
from concurrent.futures import ProcessPoolExecutor

import pytest

from flexarm import cli
from flexarm.arm import RunSpec
from flexarm.compare import sweep
from flexarm.compare.sweep import WorkerDied, local_executor


def _die(*args):
    os.kill(os.getpid(), signal.SIGKILL)


class Dies(ProcessPoolExecutor):
    def submit(self, fn, payload):
        return super().submit(_die)


def test_a_dead_worker_is_one_line_on_the_command_line(monkeypatch, capsys, tmp_path):
    def dying(args):
        with Dies(max_workers=1) as pool:
            sweep([RunSpec("case5", "modal", n_modes=2, dt=0.01)], executor=pool, cache=False)
    monkeypatch.setattr(cli, "cmd_cases", dying)
    assert cli.main(["cases"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "worker process died" in err and "Traceback" not in err
    assert issubclass(WorkerDied, RuntimeError)                     # callers catching RuntimeError still do


def test_workers_leave_ctrl_c_to_the_sweep():
    with local_executor(1) as pool:
        assert pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN


def test_a_scheduler_without_workers_is_refused_in_one_line(monkeypatch, capsys, tmp_path):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(cli, "SCHEDULER_WAIT", 1.0)
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        code = cli.main(["converge", "case5", "--study", "modes", "--values", "1,2", "--dt", "0.02",
                         "--scheduler", cluster.scheduler_address, "--cache", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--scheduler" in err and "none joined" in err
