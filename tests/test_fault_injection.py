"""Fault injection on a campaign: whatever stops or damages it, the table in the end is the table
of an uninterrupted run, exactly.

A small campaign (12 runs of 2 s, 2 per chunk, so 6 chunks) is run by ``uavtrack campaign`` in
a subprocess that pauses at a chosen point (after a chunk is recorded, after a chunk is written
but before its rename, after the rename but before the manifest knows it, with the lock held)
and is then hit with SIGINT or SIGKILL. Chunk files are truncated, cut short by rows, given
duplicated rows, replaced by a copy of another chunk or deleted. Two ``--resume`` writers start at
once on one directory. Every case is resumed and compared with the reference table.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pd = pytest.importorskip("pandas", reason="campaigns need pandas (the campaign extra)")
pytest.importorskip("pyarrow", reason="campaigns need pyarrow (the campaign extra)")

from uavtrack._io import EXIT_INTERRUPTED, EXIT_IO, EXIT_OK  # noqa: E402
from uavtrack.campaign import Campaign, chunk_path, run_campaign  # noqa: E402
from uavtrack.cli import main  # noqa: E402

CONFIG = """
name = "faults"
preset = "hover"
controllers = ["pd", "gs-pd"]
runs = 12
seed = 5
record_rate_hz = 20.0
chunk_size = 2
formats = ["parquet"]

[scenario]
duration_s = 2.0

[params]
mass_kg = { uniform = [0.9, 1.1], relative = true }
pixel_std_px = { uniform = [0.0, 0.7] }
initial_position = { uniform = [[0.5, 0.5, -4.0], [1.5, 1.5, -3.0]] }
"""

# Run the real command line, pausing at the point UT_PAUSE names ("after-chunk:N",
# "before-rename:N", "before-manifest:N" or "locked") and saying so on stdout.
DRIVER = textwrap.dedent(
    """
    import os, sys, time
    import pandas as pd
    import uavtrack.campaign.run as run
    from uavtrack.campaign.manifest import Store
    from uavtrack.cli import main

    where, _, n = os.environ.get("UT_PAUSE", "").partition(":")

    def pause():
        print("PAUSED", flush=True)
        go = os.environ.get("UT_GO")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (go and os.path.exists(go)):
            time.sleep(0.01)

    if where == "after-chunk":
        write_chunk = Store.write_chunk
        def paused_write_chunk(self, index, table):
            write_chunk(self, index, table)
            if index == int(n):
                pause()
        Store.write_chunk = paused_write_chunk
    elif where == "before-rename":
        to_parquet = pd.DataFrame.to_parquet
        def paused_to_parquet(self, path, *args, **kwargs):
            to_parquet(self, path, *args, **kwargs)
            if os.path.basename(str(path)).startswith(".chunk-%05d." % int(n)):
                pause()
        pd.DataFrame.to_parquet = paused_to_parquet
    elif where == "before-manifest":
        write_file = Store._write_file
        def paused_write_file(path, table):
            out = write_file(path, table)
            if path.name == "chunk-%05d.parquet" % int(n):
                pause()
            return out
        Store._write_file = staticmethod(paused_write_file)
    elif where == "locked":
        acquire = run.acquire
        def paused_acquire(*args, **kwargs):
            held = acquire(*args, **kwargs)
            pause()
            return held
        run.acquire = paused_acquire
    sys.exit(main(sys.argv[1:]))
    """
)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The campaign file, the driver and the reference table (one uninterrupted run)."""
    root = tmp_path_factory.mktemp("faults")
    config = root / "faults.toml"
    config.write_text(CONFIG)
    driver = root / "driver.py"
    driver.write_text(DRIVER)
    campaign = Campaign.from_toml(config)
    reference = run_campaign(campaign, root / "reference", threads=1)
    return root, config, driver, campaign, reference


def _start(driver: Path, config: Path, out: Path, pause: str, *extra: str, go: Path | None = None):
    env = {**os.environ, "UT_PAUSE": pause, "UT_GO": str(go or "")}
    argv = [sys.executable, str(driver), "campaign", str(config), "--out", str(out), "--workers", "1", *extra]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _wait_paused(proc: subprocess.Popen) -> None:
    line = proc.stdout.readline()
    if line.strip() != "PAUSED":
        proc.kill()
        raise AssertionError(f"the campaign did not pause: {line!r} {proc.communicate()}")


def _resume(config: Path, out: Path, capsys, cli: bool = False) -> list[str]:
    """Resume in this process; the messages (``cli``: ``uavtrack campaign --resume`` and its
    stderr lines, the report included; else ``run_campaign``, which writes the table only)."""
    if cli:
        argv = ["campaign", str(config), "--out", str(out), "--resume", "--no-progress", "--workers", "1"]
        assert main(argv) == 0
        return capsys.readouterr().err.splitlines()
    said: list[str] = []
    run_campaign(Campaign.from_toml(config), out, threads=1, resume=True, log=said.append)
    return [f"uavtrack: {line}" for line in said]


def _assert_reference(out: Path, reference) -> None:
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), reference, check_exact=True)


def _ran(lines: list[str]) -> list[str]:
    return sorted(line.split(": ")[1] for line in lines if line.endswith("running it again"))


@pytest.mark.parametrize(
    ("pause", "sig", "kept", "left"),
    [
        ("after-chunk:2", signal.SIGINT, 3, None),
        ("after-chunk:2", signal.SIGKILL, 3, None),
        ("before-rename:3", signal.SIGINT, 3, None),
        ("before-rename:3", signal.SIGKILL, 3, "temporary"),
        ("before-manifest:3", signal.SIGKILL, 3, "not in the manifest"),
    ],
    ids=[
        "sigint-between-chunks",
        "sigkill-between-chunks",
        "sigint-in-write",
        "sigkill-in-write",
        "sigkill-before-manifest",
    ],
)
def test_an_interrupted_campaign_resumes_to_the_uninterrupted_table(setup, capsys, pause, sig, kept, left):
    root, config, driver, _, reference = setup
    out = root / f"{pause.replace(':', '-')}-{sig.name}"
    proc = _start(driver, config, out, pause)
    _wait_paused(proc)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert "Traceback" not in stderr
        assert stderr.strip().splitlines() == [
            f"uavtrack: interrupted: {kept} of 6 chunks are kept in {out}; "
            f"resume with: uavtrack campaign {config} --out {out} --resume"
        ]
        assert not (out / "campaign.lock").exists()
        assert not list(out.rglob(".*"))  # the interrupted write cleaned up after itself
    else:
        assert proc.returncode == -signal.SIGKILL
        assert (out / "campaign.lock").exists()
    lines = _resume(config, out, capsys)
    if sig == signal.SIGKILL:
        assert any("taking over a stale lock" in line and f"PID {proc.pid}" in line for line in lines), lines
    if left == "temporary":
        assert any("removed 1 temporary file(s) left by an interrupted write" in line for line in lines), (
            lines
        )
    if left == "not in the manifest":
        assert _ran(lines) == ["chunk-00003.parquet"]
        assert any("not in the manifest" in line for line in lines), lines
    else:
        assert _ran(lines) == []
    _assert_reference(out, reference)
    assert not (out / "campaign.lock").exists()


def _corrupt(out: Path) -> None:
    def chunk(i: int) -> Path:
        return chunk_path(out, i)

    data = chunk(0).read_bytes()
    chunk(0).write_bytes(data[: len(data) // 2])  # truncated
    table = pd.read_parquet(chunk(1))
    table.iloc[:3].to_parquet(chunk(1), index=False)  # 3 of its 4 rows
    shutil.copyfile(chunk(2), chunk(3))  # a copy of another chunk
    table = pd.read_parquet(chunk(4))
    pd.concat([table.iloc[:2], table.iloc[:2]]).to_parquet(chunk(4), index=False)  # duplicated pairs
    chunk(5).unlink()  # lost


def test_damaged_chunks_are_found_reported_and_run_again(setup, capsys):
    root, config, _, _, reference = setup
    out = root / "damaged"
    shutil.copytree(root / "reference", out)
    size = chunk_path(out, 0).stat().st_size
    _corrupt(out)
    lines = _resume(config, out, capsys, cli=True)
    assert sorted(lines) == [
        f"uavtrack: chunk-00000.parquet: truncated ({size // 2} of {size} bytes): running it again",
        "uavtrack: chunk-00001.parquet: 3 rows instead of 4: running it again",
        "uavtrack: chunk-00003.parquet: a copy of chunk-00002.parquet: running it again",
        "uavtrack: chunk-00004.parquet: duplicated (run, controller) pairs (2 repeated): running it again",
        "uavtrack: chunk-00005.parquet: missing: running it again",
    ]
    _assert_reference(out, reference)
    # Nothing is left to do, and a second resume says nothing.
    assert _resume(config, out, capsys) == []
    _assert_reference(out, reference)


def test_a_truncated_chunk_never_recorded_does_not_block_resume(setup, capsys):
    root, config, _, campaign, reference = setup
    out = root / "unrecorded"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(campaign, out, threads=1, on_chunk=lambda i: i == 1 and _raise())
    data = chunk_path(out, 0).read_bytes()
    chunk_path(out, 2).write_bytes(data[:100])  # a torn chunk the manifest never heard of
    lines = _resume(config, out, capsys)
    assert lines == [
        "uavtrack: chunk-00002.parquet: not in the manifest (the previous run stopped before "
        "recording it): running it again"
    ]
    _assert_reference(out, reference)


def _raise():
    raise KeyboardInterrupt


def test_two_writers_started_at_once_one_refuses(setup):
    root, config, driver, campaign, reference = setup
    out = root / "two-writers"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(campaign, out, threads=1, on_chunk=lambda i: i == 1 and _raise())
    go = root / "go-two-writers"
    # Both pause once they hold the lock: whichever wins holds it while the other tries.
    writers = [_start(driver, config, out, "locked", "--resume", "--no-progress", go=go) for _ in range(2)]
    deadline = time.monotonic() + 60
    while all(w.poll() is None for w in writers) and time.monotonic() < deadline:
        time.sleep(0.02)
    loser = next(w for w in writers if w.poll() is not None)
    winner = next(w for w in writers if w is not loser)
    _, stderr = loser.communicate()
    assert loser.returncode == EXIT_IO, stderr
    assert "Traceback" not in stderr
    (line,) = stderr.strip().splitlines()
    assert f"is in use by another campaign (PID {winner.pid} on " in line
    assert winner.poll() is None  # still holding the lock, paused
    go.touch()
    stdout, stderr = winner.communicate(timeout=60)
    assert winner.returncode == EXIT_OK, stderr
    assert "wrote" in stdout
    _assert_reference(out, reference)
