"""Sweeps on Dask: a point equals the in-process loop run alone, bit for bit; a scheduler and a
worker started here on localhost give the same results; an interrupted sweep resumes to the
same results.csv; bad input is one line."""

import csv
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pkg_bringup.sweep import Axis, Spec, run_sweep
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.fpt_svd import FptSvdGains
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_plant.params import PlantConfig, PlantParams
from pkg_plant.stepper import PlantState, PlantStepper
from rostest_util import wait_until

ROOT = Path(__file__).resolve().parents[2]


def sweep(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pkg_bringup.sweep", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def rows(path: Path, drop=("worker",)) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_a_point_equals_the_closed_loop_run_alone_bit_for_bit(tmp_path):
    spec = Spec(("fpt_svd", "slotine_li"), (Axis("controller:fpt_svd.K", (15.0,)),
                                           Axis("controller:model_scale", (0.7,))),
                "friction", 6.0, 5.0, 1.0)
    got = run_sweep(spec, tmp_path / "sw", workers=1, log=lambda m: None)
    table = rows(tmp_path / "sw" / "results.csv")
    estimate = PlantParams(M=5.0 * 0.7, m1=6.0 * 0.7, m2=4.0 * 0.7)  # the knob, by hand
    for law, row, written in zip(("fpt_svd", "slotine_li"), got, table):
        config = ControllerConfig(law=law, estimate=estimate, fpt_svd=FptSvdGains(K=15.0))
        r = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)), make_law(config),
                            PlantState.make((0.6, -0.4, 0.0)), 6.0)
        e = (r.q - r.q_nominal)[r.t >= 5.0]
        q = r.effort[r.t >= 5.0]
        # Σ over the window of each axle's own series, as the report sums (numpy's pairwise
        # sum of one joint's values): exact, not approx
        rms = [np.sqrt(np.mean(e[:, k] ** 2)) for k in range(3)]
        tv = [np.abs(np.diff(q[:, k])).sum() for k in range(3)]
        for k in range(3):
            assert float(written[f"rms_{k + 1}"]) == float(rms[k])
            assert float(written[f"max_abs_{k + 1}"]) == float(np.abs(e[:, k]).max())
            assert float(written[f"tv_{k + 1}"]) == float(tv[k])
        assert written["diverged"] == "false" and written["diverged_at"] == ""
        assert row["worker"].startswith("tcp://127.0.0.1:")
    assert table[1]["p_hat_1"] != "" and table[0]["p_hat_1"] == ""  # FPT/SVD has no p̂


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_existing_scheduler_and_worker_give_the_same_results(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    bindir = Path(sys.executable).parent
    scheduler = subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    worker = subprocess.Popen([str(bindir / "dask"), "worker", address, "--nthreads", "1",
                               "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    log = []
    try:
        line = ""
        deadline = time.monotonic() + 60
        while "Start worker at" not in line and time.monotonic() < deadline:
            line = worker.stderr.readline()
            log.append(line)
        found = re.search(r"Start worker at:\s+(tcp://\S+)", "".join(log))
        assert found, "".join(log)
        args = ["--laws", "slotine_li,fpt_svd", "--vary", "disturbance:amplitude_scale=0:2:3",
                "--scenario", "disturbance", "--duration", "1"]
        remote = sweep(*args, "--scheduler", address, "--out", tmp_path / "remote")
        assert remote.returncode == 0, remote.stderr
        local = sweep(*args, "--workers", "2", "--out", tmp_path / "local")
        assert local.returncode == 0, local.stderr
    finally:
        for proc in (worker, scheduler):
            proc.terminate()
            proc.wait(timeout=30)
    assert rows(tmp_path / "remote" / "results.csv") == rows(tmp_path / "local" / "results.csv")
    workers = {r["worker"] for r in rows(tmp_path / "remote" / "results.csv", drop=())}
    assert workers == {found.group(1)}


def test_an_interrupted_sweep_resumes_to_the_same_results(tmp_path):
    args = ["--laws", "slotine_li,fpt_svd", "--vary", "controller:model_scale=0.4:1.2:5",
            "--vary", "plant:friction_scale=0:1:4", "--scenario", "friction",
            "--duration", "2", "--workers", "2"]
    out = tmp_path / "sw"
    first = subprocess.Popen([sys.executable, "-m", "pkg_bringup.sweep", *args, "--out",
                              str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    points = out / "points.jsonl"
    try:
        wait_until(lambda: points.exists() and len(points.read_text().splitlines()) >= 1, 120,
                   "a first finished batch")
        first.send_signal(signal.SIGINT)
        _, stderr = first.communicate(timeout=60)
    finally:
        first.kill()
    assert first.returncode == 130 and "Traceback" not in stderr, stderr
    assert stderr.strip().splitlines()[-1].startswith("sweep: interrupted"), stderr
    kept = len(points.read_text().splitlines())
    assert 0 < kept < 40, kept  # interrupted midway
    again = sweep(*args, "--out", out)
    assert again.returncode == 0, again.stderr
    assert f"({kept} kept from" in again.stdout
    whole = sweep(*args, "--out", tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr
    assert rows(out / "results.csv") == rows(tmp_path / "whole" / "results.csv")
    assert len(rows(out / "results.csv")) == 40
    assert (out / "report.md").exists() and any((out / "figures").glob("*.png"))


@pytest.mark.parametrize("args, words", [
    (["--vary", "controller:fpt_svd.KK=1:2:2"], ("fpt_svd.KK", "did you mean 'fpt_svd.K'")),
    (["--vary", "robot:x=1:2:2"], ("robot:x", "NODE")),
    (["--vary", "controller:fpt_svd.K=1:2:0"], ("fpt_svd.K=1:2:0", "COUNT")),
    (["--vary", "controller:fpt_svd.K=a:2:3"], ("fpt_svd.K=a:2:3", "numbers")),
    (["--vary", "plant:dt=0:1:2"], ("'dt'", "> 0")),
    (["--vary", "controller:fpt_svd.K=1:2:2", "--scheduler", "tcp://127.0.0.1:1"],
     ("tcp://127.0.0.1:1", "no Dask scheduler")),
])
def test_bad_input_is_one_line(tmp_path, args, words):
    proc = sweep("--laws", "fpt_svd", *args, "--duration", "1", "--out", tmp_path / "sw",
                 timeout=120)
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert all(w in lines[0] for w in words) and "Traceback" not in proc.stderr, lines[0]
    assert os.path.isdir(tmp_path) and not (tmp_path / "sw" / "results.csv").exists()


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Cluster:
    """A `dask scheduler` and one `dask worker` of this .venv as separate processes, the
    worker in a bare environment (``env -i``: no ROS variables, no AMENT_PREFIX_PATH), as on a
    cluster node; ``site=False`` starts it without site's .pth files, so without our
    (editable) packages: a cluster that lacks them."""

    def __init__(self, tmp_path, site: bool = True):
        import subprocess

        venv = ROOT / ".venv"
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        bare = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
        self.scheduler = subprocess.Popen(
            [str(venv / "bin" / "python"), "-m", "distributed.cli.dask_scheduler", "--host",
             "127.0.0.1", "--port", self.address.rsplit(":", 1)[1], "--no-dashboard"],
            env=bare, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        python = [str(venv / "bin" / "python")]
        if not site:
            bare["PYTHONPATH"] = str(next((venv / "lib").glob("python3*/site-packages")))
            python.append("-S")
        self.worker = subprocess.Popen(
            [*python, "-m", "distributed.cli.dask_worker", self.address, "--nworkers", "1",
             "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
            env=bare, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from distributed import Client

        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)

    def close(self):
        for proc in (self.worker, self.scheduler):
            proc.terminate()
            proc.wait(timeout=30)


def _rows(path):
    import csv

    with open(path) as handle:
        return [{k: v for k, v in row.items() if k != "worker"} for row in csv.DictReader(handle)]


def test_a_bare_dask_worker_needs_only_the_packages_and_gives_the_same_results(tmp_path):
    """Each task carries its nodes' values, resolved by the client: a worker started with
    env -i (no ROS environment, no scenario files) computes every point, equal to the last
    bit to the LocalCluster's."""
    spec = Spec(("slotine_li", "fpt_svd"), (Axis.parse("plant:friction_scale=0:2:3"),),
                "friction", 0.5, 0.25, 1.0)
    local = tmp_path / "local"
    local.mkdir()
    run_sweep(spec, local, workers=1, log=lambda m: None)
    cluster = _Cluster(tmp_path)
    try:
        remote = tmp_path / "remote"
        remote.mkdir()
        run_sweep(spec, remote, scheduler=cluster.address, log=lambda m: None)
    finally:
        cluster.close()
    assert _rows(remote / "results.csv") == _rows(local / "results.csv")
    assert len(_rows(local / "results.csv")) == 6


def test_a_cluster_without_our_packages_is_refused_before_any_task_runs(tmp_path):
    import subprocess

    cluster = _Cluster(tmp_path, site=False)
    try:
        out = subprocess.run(["bash", str(ROOT / "scripts" / "sweep.sh"), "--laws", "fpt_svd",
                              "--vary", "plant:friction_scale=0:1:2", "--duration", "0.2",
                              "--scheduler", cluster.address, "--out", str(tmp_path / "m")],
                             capture_output=True, text=True, timeout=120)
    finally:
        cluster.close()
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith("error")]
    assert len(lines) == 1 and "lacks pkg_common" in lines[0] and "Traceback" not in out.stderr
    assert not (tmp_path / "m" / "points.jsonl").exists() or \
        not (tmp_path / "m" / "points.jsonl").read_text()


def test_the_cluster_keeps_only_a_few_of_the_messages_it_sent():
    """Each task's message carries its points' values. Dask keeps the last 1,000 messages of
    every batched stream by default, so a 10,082-point map grew the client's process by
    125 MiB; the client's stream and the scheduler's to its worker keep at most 10."""
    from pkg_bringup.sweep import _client

    client, cluster = _client(None, 1)
    try:
        for i in range(40):
            assert client.submit(len, [i] * 100, pure=False).result() == 100
        logs = {"client": client.scheduler_comm.recent_message_log,
                **{f"scheduler to {w}": s.recent_message_log
                   for w, s in cluster.scheduler.stream_comms.items()}}
        assert len(logs) == 2
        assert all(0 < len(log) <= 10 for log in logs.values()), {
            k: len(v) for k, v in logs.items()}
    finally:
        client.close()
        cluster.close()


def test_a_huge_grid_is_generated_as_it_is_submitted():
    """A 10^7-point grid is never built: the points come from a generator, the batches are
    taken from it a few at a time, and a finished point is its position in the grid."""
    import itertools

    from pkg_bringup.sweep import GridIndex, _batches, grid_size, iter_grid

    axes = (Axis("controller:model_scale", tuple(np.linspace(0.3, 1.5, 10_000).tolist())),
            Axis("plant:friction_scale", tuple(np.linspace(0.0, 2.0, 1_000).tolist())))
    assert grid_size(axes) == 10_000_000
    points = iter_grid(axes)
    first = list(itertools.islice(points, 3))
    assert first[1] == {"controller:model_scale": 0.3, "plant:friction_scale": 2.0 / 999}
    batches = _batches(((("slotine_li", p) for p in iter_grid(axes))), 10_000_000, 2)
    assert len(next(batches)) == 16 and len(next(batches)) == 16
    spec = Spec(("slotine_li", "fpt_svd"), axes, "friction", 0.05, 0.0, 1.0)
    index = GridIndex(spec)
    assert index("slotine_li", first[2]) == 2
    assert index("fpt_svd", {"controller:model_scale": 1.5, "plant:friction_scale": 2.0}) == \
        2 * 10_000_000 - 1
    assert index("fpt_svd", {"controller:model_scale": 0.31, "plant:friction_scale": 0.0}) \
        is None  # not a value of the axis
