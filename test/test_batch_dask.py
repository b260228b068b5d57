"""plan_batch, plan_fleet and ``ccc-plan path|fleet --batch`` on a Dask distributed cluster (issue 12): a
LocalCluster of 2 worker processes on loopback gives the same output, bit for bit, as one process; the core
imports without distributed, and asking for a cluster without it is a clear error."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import warnings

import distributed  # requirements-dev.txt pins it (optional for users: the core runs without it)
import numpy as np
import pytest
from fleet_cases import random_fleet
from test_batch import _assert_same, _requests

from ccc_planner import batch
from ccc_planner.batch import plan_batch
from ccc_planner.cli import main
from ccc_planner.errors import InvalidInputError
from ccc_planner.fleet import plan_fleet


@pytest.fixture(scope="module")
def cluster():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)
        local = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                         dashboard_address=None)
    client = distributed.Client(local)
    yield local, client
    client.close()
    local.close()


def test_cluster_gives_the_same_results(cluster, monkeypatch):
    monkeypatch.setattr(batch, "PROCESS_CHUNK", 8)  # 43 paper requests: 6 tasks
    requests = _requests()
    here = plan_batch(requests)
    _assert_same(here, plan_batch(requests, client=cluster[1]), requests)
    _assert_same(here, plan_batch(requests, client=cluster[0].scheduler_address), requests)  # by address


def test_fleet_on_the_cluster_is_the_same(cluster):
    vehicles = random_fleet(np.random.default_rng(4), size=40, kinds=("random", "oc_gap", "equal"))
    here = plan_fleet(vehicles)
    there = plan_fleet(vehicles, client=cluster[1])
    assert there.arrival_time == here.arrival_time and there.feasible_times == here.feasible_times
    assert [p.to_dict() for p in there.paths] == [p.to_dict() for p in here.paths]
    assert there.min_separation == here.min_separation


def _lines(argv: list[str], text: str) -> list[str]:
    out = io.StringIO()
    assert main(argv, stdin=io.StringIO(text), stdout=out) == 0
    return out.getvalue().splitlines()


def test_cli_batches_on_the_scheduler(cluster, monkeypatch):
    monkeypatch.setattr(batch, "PROCESS_CHUNK", 8)
    address = cluster[0].scheduler_address
    paths = "".join(json.dumps({"id": i, **r}) + "\n" for i, r in enumerate(_requests()) if i != 11)  # no NaN
    assert _lines(["path", "--batch", "--scheduler", address], paths) == _lines(["path", "--batch"], paths)
    rng = np.random.default_rng(9)
    fleets = "".join(json.dumps({"id": i, "vehicles": random_fleet(rng, size=5)}) + "\n" for i in range(6))
    fleets += "not json\n" + json.dumps({"id": "bad", "vehicles": [{"start": [0, 0, 0]}]}) + "\n"
    here = _lines(["fleet", "--batch"], fleets)
    assert _lines(["fleet", "--batch", "--scheduler", address], fleets) == here
    assert [json.loads(line)["ok"] for line in here] == [True] * 6 + [False, False]
    fleet = json.dumps({"vehicles": random_fleet(rng, size=40, kinds=("random", "oc_gap"))})  # plan_batch's path
    assert _lines(["fleet", "--scheduler", address], fleet) == _lines(["fleet"], fleet)


def test_a_failing_cluster_falls_back_with_a_warning(cluster, monkeypatch):
    def lost(*args, **kwargs):
        raise distributed.comm.core.CommClosedError("the scheduler went away")

    requests = _requests()
    here = plan_batch(requests)
    monkeypatch.setattr(batch, "_solve_remotely", lost)
    with pytest.warns(RuntimeWarning, match="the Dask cluster failed"):
        _assert_same(here, plan_batch(requests, client=cluster[1]), requests)


def test_client_must_be_a_client_or_an_address():
    with pytest.raises(InvalidInputError, match="distributed.Client or a scheduler address"):
        plan_batch(_requests(), client=42)


def test_no_distributed_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    with pytest.raises(InvalidInputError, match="optional package distributed"):
        plan_batch(_requests(), client="tcp://127.0.0.1:8786")
    with pytest.raises(InvalidInputError, match="optional package distributed"):
        plan_fleet([{"start": [0, 0, 0], "goal": [5, 0, 0]}], client="tcp://127.0.0.1:8786")
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["fleet", "--batch", "--scheduler", "tcp://127.0.0.1:8786"], stdin=io.StringIO(""),
                stdout=io.StringIO()) == 2
    assert "optional package distributed" in err.getvalue()


def test_the_core_imports_without_distributed():
    code = ("import sys; sys.modules['distributed'] = None; sys.modules['dask'] = None\n"
            "import ccc_planner, ccc_planner.batch, ccc_planner.fleet, ccc_planner.fleet_cli, ccc_planner.cli\n"
            "r = ccc_planner.plan_fleet([{'start': [0, 0, 0], 'goal': [5, 0, 0]}]); print(r.arrival_time)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "5.0"


def test_only_a_fleet_on_a_cluster_uses_plan_batch(cluster, monkeypatch):
    """plan_fleet(client=...) searches the paths through plan_batch on the cluster; without a client it searches in
    this process from the sets it computed (fleet.plan_reachable, the same paths: test_fleet.py)."""
    calls = []
    original = batch.plan_batch
    monkeypatch.setattr(batch, "plan_batch", lambda requests, client=None: calls.append(len(requests))
                        or original(requests, client=client))
    vehicles = random_fleet(np.random.default_rng(1), size=33, kinds=("random",))
    here = plan_fleet(vehicles, resolution=None)
    assert calls == []
    there = plan_fleet(vehicles, resolution=None, client=cluster[1])
    assert calls == [33] and [p.to_dict() for p in there.paths] == [p.to_dict() for p in here.paths]
