"""A campaign's output directory: the lock (one writer; stale locks taken over, live ones named)
and the manifest (what it records, what resume refuses). The chunk faults themselves are in
tests/test_fault_injection.py."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import socket
import subprocess
import sys
import time

import pytest

from uavtrack.campaign import Campaign, CampaignError, uniform
from uavtrack.campaign.lock import LOCK_NAME, DirectoryLockedError, _process_start, acquire

HOST = socket.gethostname()


def _dead_pid() -> int:
    """The PID of a process that has exited (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def _write_lock(directory, **holder):
    (directory / LOCK_NAME).write_text(json.dumps(holder))


# --- the lock ------------------------------------------------------------------------------


def test_the_lock_records_its_holder_and_refuses_a_second_writer(tmp_path):
    with acquire(tmp_path) as held:
        holder = json.loads((tmp_path / LOCK_NAME).read_text())
        assert (holder["pid"], holder["host"]) == (os.getpid(), HOST)
        assert holder["started"].endswith("+00:00")
        assert held.held()
        with pytest.raises(DirectoryLockedError) as refused:
            acquire(tmp_path)
        message = str(refused.value)
        assert "\n" not in message
        assert (
            f"in use by another campaign (PID {os.getpid()} on {HOST}, since {holder['started']})" in message
        )
        assert f"remove {tmp_path / LOCK_NAME} if that process is gone" in message
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_lock_whose_holder_died_is_taken_over_with_a_message(tmp_path):
    pid = _dead_pid()
    _write_lock(tmp_path, pid=pid, host=HOST, started="2026-01-01T00:00:00+00:00")
    said = []
    with acquire(tmp_path, log=said.append) as held:
        assert held.held()
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert said == [
        f"{tmp_path / LOCK_NAME}: taking over a stale lock: its holder "
        f"(PID {pid} on {HOST}, since 2026-01-01T00:00:00+00:00) is no longer running"
    ]


@pytest.mark.skipif(_process_start(os.getpid()) is None, reason="needs /proc to read process start times")
def test_a_reused_pid_does_not_keep_a_stale_lock(tmp_path):
    # Our own PID, but a process that started at another time: the holder is gone.
    _write_lock(tmp_path, pid=os.getpid(), pid_start=_process_start(os.getpid()) - 1, host=HOST, started="x")
    said = []
    acquire(tmp_path, log=said.append).release()
    assert len(said) == 1 and "is no longer running" in said[0]


def test_a_lock_of_another_host_is_never_taken_over(tmp_path):
    _write_lock(tmp_path, pid=_dead_pid(), host="elsewhere.example", started="x")
    with pytest.raises(DirectoryLockedError, match=r"on elsewhere\.example"):
        acquire(tmp_path)


def test_an_empty_lock_file_is_stale_only_once_old(tmp_path):
    lock = tmp_path / LOCK_NAME
    lock.write_text("")
    with pytest.raises(DirectoryLockedError, match="another process is taking this lock"):
        acquire(tmp_path, attempts=3)
    past = time.time() - 60
    os.utime(lock, (past, past))
    said = []
    acquire(tmp_path, log=said.append).release()
    assert "empty or unreadable" in said[0]


def test_release_leaves_a_lock_that_is_no_longer_ours(tmp_path):
    held = acquire(tmp_path)
    _write_lock(tmp_path, pid=1, host=HOST, started="x")  # someone took it over
    assert not held.held()
    held.release()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == 1


def _race(directory, go, results):
    while not os.path.exists(go):
        time.sleep(0.001)
    try:
        with acquire(directory):
            results.put(("won", os.getpid()))
            time.sleep(0.5)  # hold it while the others try
    except DirectoryLockedError as exc:
        results.put(("refused", str(exc)))


def test_processes_racing_for_a_stale_lock_leave_one_winner(tmp_path):
    _write_lock(tmp_path, pid=_dead_pid(), host=HOST, started="x")
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    go = str(tmp_path / "go")
    procs = [context.Process(target=_race, args=(tmp_path, go, results)) for _ in range(4)]
    for p in procs:
        p.start()
    time.sleep(0.5)
    open(go, "w").close()
    outcomes = [results.get(timeout=30) for _ in procs]
    for p in procs:
        p.join(timeout=30)
    assert sorted(kind for kind, _ in outcomes) == ["refused", "refused", "refused", "won"]


# --- the manifest --------------------------------------------------------------------------

SMALL = Campaign(
    name="store",
    runs=5,
    seed=3,
    chunk_size=2,
    scenario={"duration_s": 1.0},
    params={"mass_kg": uniform(0.95, 1.05, relative=True)},
)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    pytest.importorskip("pandas", reason="campaigns need pandas (the campaign extra)")
    pytest.importorskip("pyarrow", reason="campaigns need pyarrow (the campaign extra)")
    from uavtrack.campaign import run_campaign

    out = tmp_path_factory.mktemp("finished")
    return out, run_campaign(SMALL, out, threads=1)


def test_the_manifest_records_every_chunk_with_its_checksum(finished):
    import uavtrack
    from uavtrack.campaign import build_identity

    out, table = finished
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["format"] == "uavtrack-campaign-manifest/1"
    assert manifest["config_sha256"] == SMALL.config_hash()
    assert manifest["campaign"] == json.loads(json.dumps(SMALL.to_dict()))
    assert manifest["build"]["uavtrack"] == uavtrack.__version__
    assert manifest["build"] == build_identity()
    assert manifest["chunk_count"] == 3
    entries = manifest["chunks"]
    assert [e["index"] for e in entries] == [0, 1, 2]
    assert [e["runs"] for e in entries] == [[0, 2], [2, 4], [4, 5]]
    assert [e["rows"] for e in entries] == [4, 4, 2]
    assert sum(e["rows"] for e in entries) == len(table)
    for e in entries:
        data = (out / e["file"]).read_bytes()
        assert e["bytes"] == len(data)
        assert e["sha256"] == hashlib.sha256(data).hexdigest()
    assert not (out / LOCK_NAME).exists()
    assert not [p.name for p in out.rglob(".*")]  # no temporary file left


def test_resume_refuses_another_campaign_in_one_line(finished):
    import dataclasses

    from uavtrack.campaign import run_campaign

    out, _ = finished
    for change, key in (({"seed": 4}, "seed"), ({"runs": 6}, "runs"), ({"chunk_size": 3}, "chunk_size")):
        with pytest.raises(
            CampaignError, match=rf"holds a different campaign \(differs in: {key}\)"
        ) as refused:
            run_campaign(dataclasses.replace(SMALL, **change), out, resume=True)
        assert "\n" not in str(refused.value)
    with pytest.raises(CampaignError, match=r"already holds a campaign; resume it"):
        run_campaign(SMALL, out)


def test_resume_refuses_chunks_without_a_manifest_or_a_damaged_manifest(tmp_path, finished):
    import shutil

    from uavtrack.campaign import run_campaign

    out, _ = finished
    orphans = tmp_path / "orphans"
    shutil.copytree(out / "chunks", orphans / "chunks")
    with pytest.raises(CampaignError, match=r"holds chunk files but no manifest\.json"):
        run_campaign(SMALL, orphans, resume=True)
    damaged = tmp_path / "damaged"
    shutil.copytree(out, damaged)
    (damaged / "manifest.json").write_text('{"format": ')
    with pytest.raises(CampaignError, match=r"manifest\.json: unreadable manifest"):
        run_campaign(SMALL, damaged, resume=True)
