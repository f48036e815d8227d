"""Runs on every core and on a Dask cluster give the same numbers as one after the other."""

from __future__ import annotations

import functools
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXPLORING_LEARNER, SHORT_STAGES, assert_run_lengths

from juggler.cli import main
from juggler.experiments.parallel import Executor
from juggler.experiments.protocol import Protocol, ProtocolConfig, ProtocolResults
from juggler.experiments.store import ExperienceStore
from juggler.learning import make_learner
from juggler.learning.stability import DEFAULT_STATE, estimate_jacobian
from juggler.world.params import load_world

README = Path(__file__).resolve().parents[1] / "README.md"
TINY = ProtocolConfig(drops=12, juggling_runs=3, max_hits=6, **SHORT_STAGES)


@functools.cache
def _serial_protocol() -> ProtocolResults:
    """The small protocol on lab1989, seed 1, in this process: what every executor must give
    (the same object for each test that compares with it)."""
    return Protocol(load_world("lab1989"), seed=1, config=TINY, executor=Executor(1)).run()


def _json(*args: str) -> dict:
    result = CliRunner().invoke(main, list(args))
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _without_elapsed(results: dict) -> dict:
    return {k: v for k, v in results.items() if k != "elapsed_s"}


def test_parallel_juggle_and_drop_same_numbers_for_any_jobs() -> None:
    juggle = ["juggle", "--world", "lab1989", "--runs", "6", "--max-hits", "8",
              "--learner", "constant", "--learn", "--seed", "2", "--json"]
    assert _json(*juggle, "--jobs", "1") == _json(*juggle, "--jobs", "2") \
        == _json(*juggle, "--jobs", "3")
    drop = ["drop", "--drops", "25", "--seed", "1", "--json"]
    assert _json(*drop, "--jobs", "1") == _json(*drop, "--jobs", "2")


def test_parallel_protocol_same_results_for_any_jobs() -> None:
    """The paper's protocol (small): its trials and juggling runs on 2 workers give the
    results, every hit included, of one process."""
    serial = _serial_protocol()
    parallel = Protocol(load_world("lab1989"), seed=1, config=TINY, executor=Executor(2)).run()
    assert _without_elapsed(serial.to_dict()) == _without_elapsed(parallel.to_dict())
    assert serial.hits == parallel.hits


def test_parallel_user_learner_from_a_file_reaches_the_workers(tmp_path, monkeypatch) -> None:
    """A learner class in a file beside the user (not importable by the workers) travels by
    value."""
    code = re.search(r"```python\n(# my_learner\.py.*?)```", README.read_text(), re.S).group(1)
    (tmp_path / "my_learner.py").write_text(code)
    monkeypatch.chdir(tmp_path)
    args = ["juggle", "--learner", "my_learner.py:RunningCorrection", "--learn", "--runs", "4",
            "--max-hits", "5", "--json"]
    assert _json(*args, "--jobs", "2") == _json(*args, "--jobs", "1")


def test_parallel_compare_json_and_files(tmp_path) -> None:
    args = ["compare", "--learners", "none,constant", "--worlds", "lab1989", "--seeds", "0-1",
            "--practice-hits", "6", "--runs", "3", "--max-hits", "5", "--json"]
    # (the noise floor's rows follow the learners': two more per world and seed)
    one = _json(*args, "--jobs", "1", "--out", str(tmp_path / "one"))
    two = _json(*args, "--jobs", "2", "--out", str(tmp_path / "two"))
    strip = [{k: v for k, v in e.items() if k != "store"} for e in one["results"]]
    assert strip == [{k: v for k, v in e.items() if k != "store"} for e in two["results"]]
    assert [(e["learner"], e["world"], e["seed"]) for e in one["results"]] == [
        ("none", "lab1989", 0), ("none", "lab1989", 1),
        ("constant", "lab1989", 0), ("constant", "lab1989", 1),
        ("noise floor", "lab1989", 0), ("noise floor", "lab1989", 1)]
    assert [p["learner"] for p in one["pooled"]] == ["none", "constant", "noise floor"]
    for entry in one["results"][:4]:
        assert entry["practice_hits"] == 6 and len(entry["run_hits"]) == 3
        assert_run_lengths(entry, entry["run_hits"], 5)
        assert entry["unseen"]["measured_hits"] >= 1  # ground truth beside each evaluation
    for pooled in one["pooled"]:  # the seeds' unseen errors added up
        mine = [e["unseen"] for e in one["results"] if e["learner"] == pooled["learner"]]
        assert pooled["unseen"]["contacts"] == sum(u["contacts"] for u in mine)
    for name in ("compare.json", "compare.csv", "compare.md", "mean_hits.png",
                 "survival.png"):
        assert (tmp_path / "one" / name).stat().st_size > 0
    assert "What the robot cannot see" in (tmp_path / "one" / "compare.md").read_text()
    # ρ(I - J G): none for the learners without a gain, and none for constant's sessions
    # either: six practice hits do not determine J (from the prior alone, ρ(I - J) would
    # read ~0, "converges", whatever the world).
    assert [e["rho"] for e in one["results"]] == [None] * 6
    for entry in one["results"][2:4]:
        with ExperienceStore.open(entry["store"]) as store:
            assert not estimate_jacobian(store.learned_records()[:6]).determined
    assert "ρ(I - J G)" not in (tmp_path / "one" / "compare.md").read_text()
    header = (tmp_path / "one" / "compare.csv").read_text().splitlines()[0]
    assert header.endswith(",max_hits,rho")
    # Run again into the same folder: the stores are resumed (already complete), same numbers.
    again = _json(*args, "--jobs", "1", "--out", str(tmp_path / "one"))
    assert again["results"] == one["results"]
    # With less practice asked of the same folder, each learner is the one after that much
    # practice (the first hits of its longer session), as in a fresh folder.
    less = [*args[:args.index("--practice-hits")], "--practice-hits", "3",
            *args[args.index("--practice-hits") + 2:], "--jobs", "1"]
    reused = _json(*less, "--out", str(tmp_path / "one"))
    fresh = _json(*less, "--out", str(tmp_path / "fresh"))
    assert [e["practice_hits"] for e in reused["results"][:4]] == [3, 3, 3, 3]
    assert ([{k: v for k, v in e.items() if k != "store"} for e in reused["results"]]
            == [{k: v for k, v in e.items() if k != "store"} for e in fresh["results"]])


def test_compare_refuses_a_folder_holding_another_settings_stores(tmp_path) -> None:
    """A world file edited between two comparisons into one --out: one line, what to do."""
    world = tmp_path / "w.toml"
    world.write_text("[ball]\nmass_kg = 0.06\n")
    args = ["compare", "--learners", "none", "--worlds", str(world), "--seeds", "0-0",
            "--practice-hits", "2", "--runs", "1", "--max-hits", "2", "--no-floor",
            "--jobs", "1", "--out", str(tmp_path / "out")]
    assert CliRunner().invoke(main, args).exit_code == 0
    world.write_text("[ball]\nmass_kg = 0.05\n")
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "holds a session in another world: ball.mass_kg 0.06 -> 0.05" in result.output
    assert "choose another --out" in " ".join(result.output.split())


def test_compare_and_curve_refuse_a_foreign_store_before_any_practice(tmp_path) -> None:
    """The store of another setting is found before the sweep starts: no other session has
    practised (the rls session ran first, and the refusal came when polynomial's turn came)."""
    out = tmp_path / "out"
    common = ["--seeds", "0", "--runs", "1", "--max-hits", "2", "--jobs", "1", "--out",
              str(out)]
    assert CliRunner().invoke(main, ["compare", "--learners", "polynomial", "--worlds",
                                     "lab1989", "--practice-hits", "8", "--no-floor",
                                     *common]).exit_code == 0
    for args in (["compare", "--worlds", "lab1989", "--practice-hits", "8", "--no-floor"],
                 ["curve", "--world", "lab1989", "--budgets", "8"]):
        result = CliRunner().invoke(main, [*args, "--learners", "rls,polynomial", "--param",
                                           "polynomial.min_records=7", *common])
        assert result.exit_code == 2 and "Traceback" not in result.output
        assert "holds a session with learner" in result.output
        assert "sessions" not in result.stderr  # no progress: nothing ran
        assert not list((out / "stores").glob("rls*"))


def test_compare_physical_twin_rows_follow_the_noise_floors(tmp_path) -> None:
    """``--physical-twin`` adds each world's physical twin, juggled without learning on the
    same evaluation runs as the learners and the noise floor, as rows of their own."""
    from juggler.experiments.compare import floor_task

    args = ["compare", "--learners", "none", "--worlds", "lab1989", "--seeds", "0",
            "--practice-hits", "2", "--runs", "2", "--max-hits", "40", "--physical-twin",
            "--jobs", "1", "--out", str(tmp_path), "--json"]
    out = _json(*args)
    assert out["physical_twin"] is True and out["noise_floor"] is True
    assert [e["learner"] for e in out["results"]] == ["none", "noise floor", "physical twin"]
    assert [p["learner"] for p in out["pooled"]] == ["none", "noise floor", "physical twin"]
    direct = floor_task(load_world("lab1989"), 0, 2, 40, "physical").to_dict()
    assert {k: v for k, v in out["results"][2].items() if k != "store"} == {
        k: v for k, v in direct.items() if k != "store"}
    assert out["results"][2]["world"] == "lab1989" and out["results"][2]["practice_hits"] == 0


def test_parallel_errors_are_one_line() -> None:
    result = CliRunner().invoke(main, ["juggle", "--jobs", "0"])
    assert result.exit_code == 2 and "'--jobs': 0 is not in the range x>=1" in result.output
    result = CliRunner().invoke(main, ["juggle", "--jobs", "2", "--scheduler", "tcp://x:1"])
    assert result.exit_code == 2 and "exclude each other" in result.output
    result = CliRunner().invoke(main, ["compare", "--learners", "none", "--seeds", "3-1"])
    assert result.exit_code == 2 and "--seeds '3-1'" in result.output
    with pytest.raises(ValueError, match="jobs must be an int >= 1"):
        Executor(jobs=0)


def test_an_unreachable_scheduler_is_refused_before_the_out_folder(tmp_path,
                                                                  monkeypatch) -> None:
    """A scheduler that does not answer was found only when the first runs were sent: after
    compare, curve, reproduce and budget had made their --out folder."""
    import juggler.experiments.parallel as parallel

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 0.5)
    out = tmp_path / "never"
    for command in (["compare", "--learners", "none"], ["reproduce"]):
        result = CliRunner().invoke(main, [*command, "--scheduler", "tcp://127.0.0.1:9",
                                           "--out", str(out)])
        assert result.exit_code == 2, (result.output, result.exception)
        assert result.output.startswith("juggler: error: cannot reach the Dask scheduler at "
                                        "tcp://127.0.0.1:9: "), result.output
        assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


@pytest.fixture(scope="module")
def cluster():
    import distributed  # the [test] extra installs it: a broken one fails, not skips
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as local:
        yield local.scheduler_address


def test_parallel_dask_cluster_same_numbers(cluster: str) -> None:
    """A cluster the test starts (two worker processes): juggle and the protocol give the
    local numbers."""
    juggle = ["juggle", "--world", "lab1989", "--runs", "4", "--max-hits", "6", "--seed", "3",
              "--json"]
    assert _json(*juggle, "--scheduler", cluster) == _json(*juggle, "--jobs", "1")
    remote = Protocol(load_world("lab1989"), seed=1, config=TINY,
                      executor=Executor(jobs=None, scheduler=cluster)).run()
    local = _serial_protocol()
    assert _without_elapsed(local.to_dict()) == _without_elapsed(remote.to_dict())


def test_parallel_dask_runs_a_users_learner_file(cluster: str, tmp_path, monkeypatch) -> None:
    """A learner from the user's own file (loaded under a private module name no worker can
    import) runs on the cluster with the local numbers; one that raises is reported as the
    learner's fault, with its frame. Dask's serializer sent such a class by reference, and
    every task failed to unpickle."""
    (tmp_path / "mine.py").write_text(
        "import numpy as np\n"
        "from juggler.learning import Learner\n"
        "class Mine(Learner):\n"
        "    is_fitted = True\n"
        "    def propose_aim(self, target, state):\n"
        "        if state.hit_index > 4:\n"
        "            raise RuntimeError('mine fails at hit 5')\n"
        "        return np.asarray(target, dtype=float) + [0.01, 0.0, 0.0]\n"
        "    def update(self, record): return self\n"
        "    def reset(self): return self\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("JUGGLER_TRACEBACK", raising=False)
    juggle = ["juggle", "--world", "ideal", "--learner", "mine.py:Mine", "--runs", "2",
              "--max-hits", "2", "--seed", "1", "--json"]
    assert _json(*juggle, "--scheduler", cluster) == _json(*juggle, "--jobs", "1")
    juggle[juggle.index("--max-hits") + 1] = "8"
    result = CliRunner().invoke(main, [*juggle, "--scheduler", cluster])
    assert result.exit_code == 1, (result.output, result.exception)
    assert result.stderr.startswith("juggler: error: learner 'mine.py:Mine' raised "
                                    "RuntimeError: mine fails at hit 5\n"), result.stderr
    assert '<dynamic-code>", line 7, in propose_aim' in result.stderr


def test_compare_with_a_users_learner_file_on_workers(tmp_path, monkeypatch) -> None:
    """compare with ``LABEL=file.py:Class`` on two workers gives the numbers of one process,
    and its stores can be evaluated. A worker gets the class by value, without its file: it
    recorded the class under its private module name, which nothing could import back, and
    the sweep failed with a traceback."""
    (tmp_path / "mine.py").write_text(
        "import numpy as np\n"
        "from juggler.learning import Learner\n"
        "class Mine(Learner):\n"
        "    is_fitted = True\n"
        "    def __init__(self, rate=0.3):\n"
        "        self.rate = rate\n"
        "        self.reset()\n"
        "    def reset(self):\n"
        "        self.delta_ = np.zeros(3); return self\n"
        "    def update(self, record):\n"
        "        self.delta_ += self.rate * np.subtract(record.result, record.target)\n"
        "        return self\n"
        "    def propose_aim(self, target, state):\n"
        "        return np.asarray(target, float) - self.delta_\n")
    monkeypatch.chdir(tmp_path)
    args = ["compare", "--learners", "mine=mine.py:Mine", "--worlds", "lab1989", "--seeds",
            "0-1", "--practice-hits", "12", "--runs", "2", "--max-hits", "10", "--no-floor",
            "--json"]
    one = _json(*args, "--jobs", "1", "--out", "one")
    two = _json(*args, "--jobs", "2", "--out", "two")
    spec = f"{tmp_path / 'mine.py'}:Mine"
    assert [entry["learner"] for entry in two["learners"]] == [spec]
    strip = [{k: v for k, v in e.items() if k != "store"} for e in one["results"]]
    assert strip == [{k: v for k, v in e.items() if k != "store"} for e in two["results"]]
    evaluated = _json("evaluate", "--store", "two/stores/mine--lab1989--seed1.db", "--runs",
                      "2", "--max-hits", "5", "--json")
    assert evaluated["learner"]["learner"] == spec


def test_learning_curve_points_and_files(tmp_path) -> None:
    """One session per learner and seed, evaluated after each budget; same for any jobs."""
    args = ["curve", "--learners", "constant,rls", "--world", "lab1989", "--seeds", "0",
            "--budgets", "4,8", "--runs", "2", "--max-hits", "5", "--json"]
    one = _json(*args, "--jobs", "1", "--out", str(tmp_path / "one"))
    two = _json(*args, "--jobs", "2", "--out", str(tmp_path / "two"))
    assert [(c["learner"], c["practice_hits"]) for c in one["curves"]] == [
        ("constant", 4), ("constant", 8), ("rls", 4), ("rls", 8)]
    assert one["curves"] == two["curves"]
    import juggler
    assert one["software"] == juggler.software_versions()
    assert [e["practice_hits"] for e in one["results"]] == [4, 8, 4, 8]
    # Each point's ρ(I - J G), J from the records it was fitted on: both learners have a
    # gain, but 4 or 8 practice hits do not determine J, so no point has a ρ.
    for entry in one["results"]:
        with ExperienceStore.open(entry["store"]) as store:
            records = store.learned_records()[:entry["practice_hits"]]
        assert make_learner(entry["learner"]).fit(records).iteration_gain(
            DEFAULT_STATE).shape == (3, 3)
        assert not estimate_jacobian(records).determined and entry["rho"] is None
    assert (tmp_path / "one" / "learning_curve.png").stat().st_size > 0
    assert len(list((tmp_path / "one" / "stores").glob("*.db"))) == 2
    # Each point's practice runs are those its first hits took: the whole session's runs at
    # the largest budget (lab1989's unlearned runs last a few hits, so more than one).

    for learner in ("constant", "rls"):
        runs = [e["practice_runs"] for e in one["results"] if e["learner"] == learner]
        [store] = (tmp_path / "one" / "stores").glob(f"{learner}--*.db")
        with ExperienceStore.open(store) as opened:
            assert runs == [opened.runs_to_learn(4), len(opened.runs())]
        assert 1 < runs[0] <= runs[1]


def test_compare_store_names_of_long_world_names_differ() -> None:
    """Two worlds whose names differ only before their last 60 characters (several --set)
    got one store file, so a valid comparison failed; a long name now ends with its hash."""
    from juggler.experiments.compare import SLUG_MAX, _slug

    tail = " (cameras.latency_s=0.03, paddle.surface_curvature_per_m=[0.0, 0.0])"
    one, two = _slug("lab1989" + tail), _slug("workshop" + tail)
    assert one != two and len(one) == len(two) == SLUG_MAX
    assert _slug("lab1989") == "lab1989" and _slug("a b/c") == "a_b_c"  # short names as before


def _children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found.update(int(c) for c in (task / "children").read_text().split())
    return found


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status  # a zombie has ended


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_sweep_stopped_by_sigterm_stops_its_workers(tmp_path) -> None:
    """SIGTERM to compare's own process (not its group) ended it at once and left its loky
    workers practising, orphaned, into the stores a re-run would then race them for."""
    import signal
    import subprocess
    import time

    out = tmp_path / "out"
    child = subprocess.Popen(
        [sys.executable, "-m", "juggler.cli", "compare", "--learners", "polynomial",
         "--seeds", "0-3", "--practice-hits", "400", "--runs", "1", "--max-hits", "5",
         "--no-floor", "--jobs", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    workers: set[int] = set()
    while time.monotonic() < deadline and child.poll() is None:
        workers = {p for p in _children(child.pid)
                   if "popen_loky" in open(f"/proc/{p}/cmdline").read()}
        if len(workers) == 2 and list(out.glob("stores/*.db")):
            break
        time.sleep(0.1)
    assert len(workers) == 2, "the sweep ended before its workers were seen"
    child.send_signal(signal.SIGTERM)
    _, stderr = child.communicate(timeout=60)
    assert child.returncode == 143, stderr
    assert stderr.rstrip("\n").splitlines()[-1] == (  # after progress, no empty line
        f"juggler: terminated (SIGTERM): every session's practice so far is in {out}/stores; "
        "go on with the same command (the same --out)")
    assert not stderr.startswith("\n") and "\n\n" not in stderr, stderr  # no empty line
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers)


def test_runs_in_threads_of_one_process_give_the_numbers_of_one_thread() -> None:
    """A Dask worker runs its tasks in threads (``dask worker`` starts one per core unless
    told ``--nthreads 1``). Their runs shared the process's one lab of the world and
    stepped it at once: a worker with two threads gave other numbers than a local run."""
    from concurrent.futures import ThreadPoolExecutor

    from juggler.experiments.parallel import juggling_run
    from juggler.learning import make_learner

    params = load_world("lab1989")
    tasks = [(params, make_learner("none"), seed, 6)
             for seed in np.random.SeedSequence(3).spawn(4)]
    alone = [juggling_run(*task) for task in tasks]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(lambda task: juggling_run(*task), tasks))
    assert [r.hits for r in threaded] == [r.hits for r in alone]
    assert threaded == alone


def _serve(reply: bytes | None):
    """A TCP server on a free port of this machine that answers every connection with
    ``reply`` (None: says nothing, as an HTTP server does to a Dask handshake); its address."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))

    def answer(conn) -> None:
        try:
            if reply is not None:
                conn.sendall(reply)
            conn.recv(1 << 16)
        except OSError:
            pass

    def accept() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            threading.Thread(target=answer, args=(conn,), daemon=True).start()

    threading.Thread(target=accept, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.mark.parametrize("reply, said", [
    (b"SSH-2.0-OpenSSH_9.6\r\n" + bytes(range(256)) * 4, "what answers there is not a Dask"),
    (None, "something answers there but not as a Dask scheduler within 1 s"),
])
def test_a_scheduler_address_where_something_else_answers_is_refused(reply, said,
                                                                     monkeypatch) -> None:
    """Bytes that are not Dask's gave a 72-line traceback ending in a MemoryError of
    2.8 EiB; a server that says nothing (the dashboard's port, next to the scheduler's) was
    waited for for ever."""
    import juggler.experiments.parallel as parallel

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 0.5)
    server, address = _serve(reply)
    try:
        result = CliRunner().invoke(main, ["juggle", "--world", "ideal", "--runs", "2",
                                           "--scheduler", address])
    finally:
        server.close()
    assert result.exit_code == 2, (result.output, result.exception)
    assert result.output.startswith(f"juggler: error: cannot reach the Dask scheduler at "
                                    f"{address}: {said}"), result.output
    assert len(result.output.strip().splitlines()) == 1


def test_a_cluster_whose_workers_have_gone_is_given_up_in_one_line(monkeypatch) -> None:
    """A cluster whose workers had all gone (or had stopped at their first task, without
    juggler) was waited on for ever. One that has had no worker yet is waited for: its
    workers may be starting, or queued as batch jobs."""
    import threading
    import time

    import distributed

    import juggler.experiments.parallel as parallel

    monkeypatch.setattr(parallel, "NO_WORKERS_TIMEOUT_S", 0.5)
    monkeypatch.setattr(parallel, "WATCH_S", 0.2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as local:
        threading.Timer(2.0, lambda: local.scale(0)).start()
        with pytest.raises(parallel.ClusterError, match="every worker of the Dask cluster at "
                           r"\S+ has gone, for 0.5 s now, with 1 of 1 tasks to go"):
            Executor(jobs=None, scheduler=local.scheduler_address).map(time.sleep, [(60,)])
    with distributed.LocalCluster(n_workers=0, dashboard_address=None) as empty:
        # No worker yet: still waiting after well over the time-out, then one comes.
        threading.Timer(1.5, lambda: empty.scale(1)).start()
        assert Executor(jobs=None, scheduler=empty.scheduler_address).map(abs, [(-2,)]) == [2]


def test_a_worker_with_other_juggler_code_is_refused(cluster: str, monkeypatch) -> None:
    """A worker running another juggler (an edited copy, another version) gave its own
    numbers, recorded under this machine's version, without a word."""
    import juggler.experiments.parallel as parallel

    payload_code = parallel.code_fingerprint()
    assert len(payload_code) == 64
    with pytest.raises(parallel.ClusterError, match="runs other juggler code than this"):
        parallel._unpickled_indexed(b"", "0" * 64, {})  # refused before the payload is read
    monkeypatch.setattr(parallel, "code_fingerprint", lambda: "f" * 64)  # this side only
    with pytest.raises(parallel.ClusterError, match=r"code [0-9a-f]{12} there, ffffffffffff "
                                                    r"here\): its numbers would not be"):
        Executor(jobs=None, scheduler=cluster).map(abs, [(-1,)])


def test_a_worker_with_other_software_or_machine_code_is_refused(cluster: str,
                                                                 monkeypatch) -> None:
    """The same juggler beside another MuJoCo, or another OpenBLAS kernel (a worker whose
    CPU has AVX-512 and whose NumPy was loaded before juggler), computes other numbers:
    measured, MuJoCo 4.0.1 and 4.1.0 gave reproduce results that differ in 158 of 506
    fields, and OpenBLAS's kernels fitted different sweet spots (``juggler.numerics``)."""
    import juggler
    import juggler.experiments.parallel as parallel

    ours = juggler.software_versions()
    code = parallel.code_fingerprint()
    assert parallel._unpickled_indexed(
        __import__("cloudpickle").dumps((abs, 0, -3)), code, ours) == (0, 3)
    with pytest.raises(parallel.ClusterError, match=r"mujoco \S+ there, 0.0.1 here\): its "
                       "numbers would not be this machine's; install the same versions on "
                       "every worker$"):
        parallel._unpickled_indexed(b"", code, {**ours, "mujoco": "0.0.1"})
    major, minor = ours["python"].split(".")[:2]
    patched = {**ours, "python": f"{major}.{minor}.999"}  # computes alike: accepted
    assert parallel._unpickled_indexed(
        __import__("cloudpickle").dumps((abs, 1, -4)), code, patched) == (1, 4)
    with pytest.raises(parallel.ClusterError, match=r"python \S+ there, 2.7.18 here"):
        parallel._unpickled_indexed(b"", code, {**ours, "python": "2.7.18"})
    # This side only: the worker, another process, reports its own.
    monkeypatch.setattr(juggler, "software_versions",
                        lambda: {**ours, "blas_kernel": "openblas SkylakeX"})
    with pytest.raises(parallel.ClusterError, match=r"blas_kernel openblas \S+ there, openblas "
                       r"SkylakeX here\).*start the worker with OPENBLAS_CORETYPE='Haswell' "
                       r"NPY_DISABLE_CPU_FEATURES='X86_V4 AVX512_ICL AVX512_SPR'"):
        Executor(jobs=None, scheduler=cluster).map(abs, [(-1,)])


def test_a_task_that_kills_its_workers_is_named_in_one_line() -> None:
    """A task whose workers all died gave a 48-line KilledWorker traceback naming
    ``_unpickled_indexed-<uuid>``."""
    import os

    import dask
    import distributed

    from juggler.experiments.parallel import ClusterError

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as local:
        with pytest.raises(ClusterError, match=r"task 1 of 1 \(_exit\) killed every Dask "
                                               r"worker that ran it"):
            Executor(jobs=None, scheduler=local.scheduler_address).map(os._exit, [(3,)])


def test_a_sweep_folder_the_worker_cannot_see_is_said_so(tmp_path) -> None:
    """On a worker that did not see the client's --out, the error said only that the
    folder did not exist (it did, on the client)."""
    from juggler.experiments.compare import resumed_practice
    from juggler.experiments.store import StoreError
    from juggler.learning import make_learner

    with pytest.raises(StoreError, match="--out must be on a file system that every worker "
                                         "sees under the same path"):
        resumed_practice(load_world("ideal"), make_learner("none"), hits=5, seed=0,
                         store_path=tmp_path / "elsewhere" / "stores" / "s.db")


def test_losing_the_scheduler_mid_run_is_one_line(monkeypatch) -> None:
    """A scheduler gone mid-sweep gave an 88-line FutureCancelledError traceback."""
    import threading
    import time

    import distributed

    import juggler.experiments.parallel as parallel

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 2.0)  # also the client's reconnecting
    local = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                     dashboard_address=None)
    threading.Timer(3.0, local.close).start()
    with pytest.raises(parallel.ClusterError, match=r"lost the Dask scheduler at tcp://\S+ "
                                                    r"with 1 of 1 tasks to go"):
        Executor(jobs=None, scheduler=local.scheduler_address).map(time.sleep, [(30,)])


def test_a_tasks_own_os_error_is_not_taken_for_a_lost_scheduler(cluster: str) -> None:
    import os

    with pytest.raises(FileNotFoundError):
        Executor(jobs=None, scheduler=cluster).map(os.stat, [("/no/such/file",)])


def test_compare_of_one_seed_pools_to_its_entry(tmp_path) -> None:
    """With one seed the pooled row is the entry: the same runs, the same interval (it was
    drawn from another stream, so compare.md and compare.csv disagreed)."""
    result = _json("compare", "--learners", "none", "--worlds", "lab1989", "--seeds", "3",
                   "--practice-hits", "2", "--runs", "4", "--max-hits", "6", "--no-floor",
                   "--jobs", "1", "--out", str(tmp_path / "out"), "--json")
    (entry,), (pooled,) = result["results"], result["pooled"]
    assert pooled["hits"] == entry["run_hits"] and pooled["ci95"] == entry["ci95"]


def test_parallel_learner_drawing_random_numbers_same_for_any_jobs(tmp_path) -> None:
    """A learner's draws come from its run's seed (``Learner.rng``): the same runs for any
    ``--jobs``, and the draws matter (another scale, other runs)."""
    (tmp_path / "exploring.py").write_text(EXPLORING_LEARNER)
    args = ["juggle", "--learner", f"{tmp_path / 'exploring.py'}:Exploring", "--learn", "--runs",
            "4", "--max-hits", "5", "--seed", "3", "--json"]
    serial = _json(*args, "--jobs", "1")
    assert serial == _json(*args, "--jobs", "2")
    assert serial["runs"] != _json(*args, "--jobs", "1", "--param", "scale=0.05")["runs"]


def test_a_local_worker_that_dies_is_named_in_one_line() -> None:
    """A loky worker killed (out of memory, a crash) gave joblib's 61-line
    TerminatedWorkerError traceback, with nothing about what was kept."""
    import os

    from juggler.experiments.parallel import ClusterError, WorkerMismatchError

    with pytest.raises(ClusterError, match=r"a worker process died with \d of 2 tasks "
                                           r"\(_exit\) to go") as caught:
        Executor(jobs=2).map(os._exit, [(3,), (3,)])
    assert not isinstance(caught.value, WorkerMismatchError)  # running again may go on


def test_a_task_a_worker_cannot_load_is_one_line_and_no_retry_advice(monkeypatch,
                                                                      capsys) -> None:
    """A module a user learner imports, missing on a Dask worker, gave a traceback from
    unpickling; and "go on with the same command" was added to errors a rerun repeats."""
    import juggler.experiments.parallel as parallel
    from juggler import cli

    payload = b"cno_such_module_on_this_worker\nthing\n."  # pickle: a global from a module
    with pytest.raises(parallel.WorkerMismatchError, match=r"cannot load the task "
                       r"\(ModuleNotFoundError: No module named 'no_such_module_on_this_"
                       r"worker'\): install there whatever a learner's code imports"):
        parallel._unpickled_indexed(payload, parallel.code_fingerprint(),
                                    __import__("juggler").software_versions())
    monkeypatch.setattr(cli, "_interrupt_hint", "go on with the same command")
    for error, said in ((parallel.WorkerMismatchError("other code"), "other code"),
                        (parallel.ClusterError("lost it"), "lost it; go on with the same command")):
        def fails(error=error):
            raise error
        with pytest.raises(SystemExit):
            cli.friendly_errors(fails)()
        assert capsys.readouterr().err == f"juggler: error: {said}\n"


def test_a_scheduler_address_dask_cannot_use_is_one_line() -> None:
    """``tls://`` (juggler passes no security settings) raised Dask's TypeError."""
    from juggler.experiments.parallel import ClusterError

    with pytest.raises(ClusterError, match=r"cannot connect to the Dask scheduler at "
                                           r"tls://127.0.0.1:9 \(TypeError: .*tcp://"):
        Executor(scheduler="tls://127.0.0.1:9").check_reachable()
