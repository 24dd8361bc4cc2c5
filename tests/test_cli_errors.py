"""The command line's failures (issue 17 item 1): one line on stderr, no traceback, the exit
code documented in ``uavtrack --help`` (the constants of uavtrack._io), and output paths
checked before anything is simulated.

Most commands run in-process through uavtrack.cli.main with the simulator replaced by one
that fails the test if called; a few run as real subprocesses.
"""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import pytest

import uavtrack
from uavtrack import _core, _io, simulation
from uavtrack.cli import main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def no_simulation(monkeypatch):
    """Every entry into the simulator (Python or C++, single or batch) is recorded and fails."""
    calls: list[str] = []

    def refuse(name):
        def fail(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"{name} was called before the output paths were checked")

        return fail

    monkeypatch.setattr(simulation, "simulate", refuse("uavtrack.simulation.simulate"))
    monkeypatch.setattr(simulation, "simulate_batch", refuse("uavtrack.simulation.simulate_batch"))
    monkeypatch.setattr(_core, "simulate", refuse("_core.simulate"))
    monkeypatch.setattr(_core, "simulate_batch", refuse("_core.simulate_batch"))
    return calls


def one_line_error(capsys, argv, code):
    """Run ``uavtrack argv``; check the exit code and that stderr is one error line; return it."""
    got = main([str(a) for a in argv])
    _, err = capsys.readouterr()
    assert got == code, f"exit {got}, expected {code}; stderr: {err!r}"
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), f"not one line: {err!r}"
    assert err.startswith("uavtrack: error: ")
    return err.strip()


def bad_output_commands(tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("not a directory\n")
    a_dir = tmp_path / "a_directory"
    a_dir.mkdir()
    # (command, the output path it names, the reason)
    return [
        (["run", "hover", "--save", "/proc/run.npz"], "/proc/run.npz", "cannot create a file in /proc"),
        (["run", "hover", "--csv", a_file / "run.csv"], a_file / "run.csv", f"{a_file} is not a directory"),
        (["run", "hover", "--csv", a_dir], a_dir, "is a directory, a file name is needed"),
        (["run", "hover", "--save", tmp_path / "no" / "r.npz"], tmp_path / "no" / "r.npz", "does not exist"),
        (["run", "hover", "--plot", a_file], a_file, "exists and is not a directory"),
        (
            ["run", "hover", "--plot", a_file / "x" / "figs"],
            a_file / "x" / "figs",
            f"{a_file} is not a directory",
        ),
        (["run", "hover", "--animate", a_dir], a_dir, "is a directory"),
        (["run", "hover", "--animate", "/proc/view.gif"], "/proc/view.gif", "cannot create a file in /proc"),
        (["run", "hover", "--csv", tmp_path / "ok.csv", "--save", a_dir], a_dir, "is a directory"),
        (["figures", a_file], a_file, "exists and is not a directory"),
        (["figures", "/proc/figs"], "/proc/figs", "cannot create a file in /proc"),
    ]


def test_each_bad_output_path_is_one_line_and_exit_3_before_any_simulation(tmp_path, capsys, no_simulation):
    for argv, path, reason in bad_output_commands(tmp_path):
        line = one_line_error(capsys, argv, _io.EXIT_IO)
        flag = "figures" if argv[0] == "figures" else argv[argv.index(path) - 1]
        assert line.startswith(f"uavtrack: error: {flag} {path}: "), line
        assert reason in line, line
    assert no_simulation == []
    assert not (tmp_path / "ok.csv").exists()  # nothing was written either


def test_an_unwritable_directory_is_refused_before_any_simulation(tmp_path, capsys, no_simulation):
    line = one_line_error(capsys, ["run", "hover", "--csv", "/sys/run.csv"], _io.EXIT_IO)
    assert "cannot create a file in /sys" in line
    assert no_simulation == []


def test_a_device_that_fails_at_write_time(capsys):
    # /dev/full accepts open() and fails each write with ENOSPC: only writing can tell
    line = one_line_error(capsys, ["run", "hover", "--duration", "1", "--csv", "/dev/full"], _io.EXIT_IO)
    assert line == "uavtrack: error: --csv /dev/full: write failed: No space left on device"
    line = one_line_error(capsys, ["run", "hover", "--duration", "1", "--save", "/dev/full"], _io.EXIT_IO)
    assert "--save /dev/full: write failed" in line


def test_a_disk_that_fills_up_at_write_time_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    import numpy as np

    old = tmp_path / "run.npz"
    old.write_bytes(b"the previous result")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np.lib.format, "write_array", full)
    line = one_line_error(capsys, ["run", "hover", "--duration", "1", "--save", old], _io.EXIT_IO)
    assert line == f"uavtrack: error: --save {old}: write failed: No space left on device"
    assert old.read_bytes() == b"the previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


def test_mp4_without_imageio_ffmpeg_is_exit_4_before_any_simulation(
    tmp_path, capsys, monkeypatch, no_simulation
):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    line = one_line_error(capsys, ["run", "hover", "--animate", tmp_path / "v.mp4"], _io.EXIT_MISSING_EXTRA)
    assert "imageio_ffmpeg" in line
    assert "pip install 'uavtrack[anim]'" in line
    assert no_simulation == []


def test_campaign_without_pandas_is_exit_4(tmp_path, capsys, monkeypatch, no_simulation):
    for name in ("pandas", "pyarrow"):
        monkeypatch.setitem(sys.modules, name, None)
    config = REPO / "campaigns" / "small.toml"
    line = one_line_error(capsys, ["campaign", config, "--out", tmp_path / "c"], _io.EXIT_MISSING_EXTRA)
    assert "uavtrack[campaign]" in line
    assert no_simulation == []


def test_ctrl_c_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "simulate", interrupted)
    assert one_line_error(capsys, ["run", "hover"], _io.EXIT_INTERRUPTED) == "uavtrack: error: interrupted"
    line = one_line_error(capsys, ["figures", "--no-progress", tmp_path / "figs"], _io.EXIT_INTERRUPTED)
    assert line == "uavtrack: error: interrupted"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "hover", "--duration", "-5"], "--duration must be finite and > 0, got -5"),
        (["run", "hover", "--seed", "-1"], "--seed must be an integer in [0, 2**64 - 1], got -1"),
        (["run", "hover", "--animate", "view.avi"], "--animate view.avi: the file must end in .gif or .mp4"),
        (["run", "nope"], "unknown scenario 'nope'"),
        (["run", "hover", "--set", "mass"], "--set expects FIELD=VALUE, got 'mass'"),
        (["run", "hover", "--set", "mas_kg=2"], "'mas_kg' is not a Scenario field (did you mean mass_kg?)"),
        (
            ["run", "hover", "--set", "mass_kg=heavy"],
            "--set mass_kg=heavy: mass_kg must be a number, got 'heavy'",
        ),
        (["run", "hover", "--set", "seed=1.5"], "seed must be an integer, got '1.5'"),
        (["run", "hover", "--set", "enforce_fov=maybe"], "enforce_fov must be true or false, got 'maybe'"),
        (["run", "hover", "--set", "mass_kg=-1"], "mass_kg"),
        (["run", "hover", "--set", "initial_position=1,2"], "initial_position must have 3 components"),
        (["run", "hover", "--set", "seed=1", "--set", "seed=2"], "--set seed is given twice"),
        (
            ["run", "hover", "--duration", "5", "--set", "duration_s=6"],
            "--duration and --set duration_s both given",
        ),
        (["figures", "out", "--dpi", "0"], "--dpi must be > 0, got 0"),
        (["table2", "--duration", "-1"], "--duration must be finite and > 0, got -1"),
        (["gains", "nope"], "unknown scenario 'nope'"),
    ],
)
def test_usage_errors_are_exit_2_and_name_what_was_typed(capsys, no_simulation, argv, message):
    line = one_line_error(capsys, argv, _io.EXIT_USAGE)
    assert message in line
    assert no_simulation == []


def test_set_errors_carry_the_python_api_message(capsys, no_simulation):
    line = one_line_error(capsys, ["run", "hover", "--set", "mass_kg=-1"], _io.EXIT_USAGE)
    with pytest.raises(ValueError) as python:  # noqa: PT011 - compared below
        uavtrack.presets.hover(mass_kg=-1.0)
    assert str(python.value) in line


def test_a_run_that_does_not_end_ok_is_exit_1(capsys):
    code = main(["run", "hover", "--controller", "pd", "--set", "mass_kg=3.5", "--duration", "5"])
    out, err = capsys.readouterr()
    assert code == _io.EXIT_RUN_NOT_OK
    assert "ground_contact" in out or "target plane" in out
    assert err == ""


def test_help_documents_every_exit_code(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "exit codes:" in out
    for code in (
        _io.EXIT_OK,
        _io.EXIT_RUN_NOT_OK,
        _io.EXIT_USAGE,
        _io.EXIT_IO,
        _io.EXIT_MISSING_EXTRA,
        _io.EXIT_INTERRUPTED,
    ):
        assert any(line.split()[:1] == [str(code)] for line in out.splitlines()), code


@pytest.mark.parametrize(
    ("argv", "code", "expected"),
    [
        (
            ["run", "hover", "--save", "/proc/run.npz"],
            _io.EXIT_IO,
            "--save /proc/run.npz: cannot create a file in /proc",
        ),
        (["figures", "README.md"], _io.EXIT_IO, "figures README.md: exists and is not a directory"),
        (
            ["run", "hover", "--duration", "1", "--csv", "/dev/full"],
            _io.EXIT_IO,
            "--csv /dev/full: write failed",
        ),
        (["run", "hover", "--duration", "0"], _io.EXIT_USAGE, "--duration must be finite and > 0, got 0"),
    ],
)
def test_real_subprocess_runs(argv, code, expected):
    proc = subprocess.run(
        [sys.executable, "-m", "uavtrack", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=REPO,
    )
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.startswith(f"uavtrack: error: {expected}")
    assert proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr
    if code != _io.EXIT_IO or "/dev/full" not in expected:
        assert proc.stdout == ""  # nothing ran, so nothing was reported
