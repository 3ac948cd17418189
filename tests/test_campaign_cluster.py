"""A real cluster: ``dask scheduler`` and two ``dask worker`` processes on the loopback
interface, a campaign through ``dmfb batch --scheduler``, one worker killed mid-run."""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scheduler import campaign as cp

BIN = Path(sys.executable).parent
PROBLEMS = ["examples/entropy_fig1", "examples/high_performance_fig5"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout: float = 60) -> list[str]:
    from distributed import Client

    with Client(address, timeout=timeout) as client:
        client.wait_for_workers(n, timeout=timeout)
        return sorted(client.scheduler_info()["workers"])


def _rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.endswith("}")]


def test_campaign_on_a_cluster_survives_a_killed_worker(tmp_path):
    dask = shutil.which("dask", path=str(BIN)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command line is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]
    try:
        workers = []
        for _ in range(2):
            workers.append(subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                 "--host", "127.0.0.1", "--preload", "scheduler.campaign"], **quiet))
        procs += workers
        t0 = time.monotonic()
        out = tmp_path / "rows.jsonl"
        cmd = [str(BIN / "dmfb"), "batch", *PROBLEMS, "-s", "astar,iaca", "--seeds", "0-2",
               "--time-limit", "0.5", "--scheduler", address, "-o", str(out)]
        time.sleep(0.5)  # the scheduler's port is open (the client also retries)
        batch = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(batch)
        _wait_for_workers(address, 2)  # both work before the kill
        print(f"workers up after {time.monotonic() - t0:.1f} s")
        deadline = time.monotonic() + 60
        while len(_rows(out)) < 2 and batch.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        before = _rows(out)
        victim = workers[1]
        victim.send_signal(signal.SIGKILL)
        victim.wait(10)
        print(f"killed after {time.monotonic() - t0:.1f} s, {len(before)} rows")
        stdout, stderr = batch.communicate(timeout=120)
        print(f"done after {time.monotonic() - t0:.1f} s")
        assert batch.returncode in (0, 1), stderr
        rows = _rows(out)
        expected = cp.routing_tasks(PROBLEMS, [("astar", {}), ("iaca", {})], [0, 1, 2],
                                    time_limit=0.5)
        assert len(before) < len(expected), "the campaign ended before the kill"
        ids = [r["task"] for r in rows]
        assert len(ids) == len(set(ids)) == len(expected)  # every row, once
        assert set(ids) == {t.id for t in expected}
        assert all(r["status"] in ("ok", "unrouted") for r in rows), [r["reason"] for r in rows]
        # after the kill (and one result already on its way) only the live worker works
        assert len({r["worker"] for r in rows[len(before) + 1:]}) == 1
        assert "12 rows" in stdout
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.kill()
                p.wait(10)
