"""What a campaign refuses before anything runs, and how: hostile or empty campaign files, a
number of runs no machine can fly, a check() that stays bounded, a missing extra, an output
directory that cannot be written, Ctrl-C. Every refusal is one line naming what is wrong.
None of these tests needs pandas except where it says so."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

from uavtrack._io import EXIT_INTERRUPTED, EXIT_IO, EXIT_MISSING_EXTRA, EXIT_USAGE
from uavtrack.campaign import (
    CHECK_RUNS,
    MAX_CHUNKS,
    MAX_RUNS,
    Campaign,
    CampaignError,
    add_cli_parser,
    choice,
    normal,
    run_cli,
    uniform,
)

GOOD = """
runs = 4
seed = 1
chunk_size = 2
[scenario]
duration_s = 1.0
[params]
mass_kg = { uniform = [0.95, 1.05], relative = true }
"""


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="uavtrack")
    add_cli_parser(parser.add_subparsers(dest="command", required=True))
    return run_cli(parser.parse_args(["campaign", *argv]))


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _never_simulate(*args, **kwargs):
    raise AssertionError("a simulation ran although the campaign was refused")


@pytest.fixture
def no_runs(monkeypatch):
    import uavtrack.campaign.run

    monkeypatch.setattr(uavtrack.campaign.run, "simulate_batch", _never_simulate)


# --- the campaign file ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", r"a campaign must say how many runs \(runs = N\) and what varies \(a \[params\] table"),
        (b"# nothing but a comment\n", r"how many runs .* and what varies"),
        (b'preset = "hover"\nruns = 50\n', r"a campaign must say what varies \(a \[params\] table"),
        (
            b"[params]\nmass_kg = { uniform = [2.0, 2.5] }\n",
            r"a campaign must say how many runs \(runs = N\);",
        ),
        (b"runs = 5\n[params]\n", r"must say what varies"),
        (
            b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
            r"a binary file \(it holds NUL bytes\), not a TOML campaign file",
        ),
        ("runs = 5 # caf\u00e9\n".encode("latin-1"), r"not UTF-8 text \(byte 14 is 0xe9\)"),
        ("runs = 5\n".encode("utf-16"), r"UTF-16 text; save the campaign file as UTF-8"),
        (b"runs = 5\n[params\nmass_kg = 1.0\n", r"invalid TOML: .*\(at line 2, column \d+\)"),
        (b'runs = 5\nseed = "x\n', r"invalid TOML: .*line 2"),
    ],
)
def test_a_bad_campaign_file_is_one_line_naming_the_file(tmp_path, capsys, no_runs, content, message):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(CampaignError, match=message) as raised:
        Campaign.from_toml(path)
    assert str(raised.value).startswith(f"{path}: ")
    assert _cli([str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == EXIT_USAGE
    line = _one_line(capsys.readouterr().err)
    assert line.startswith(f"uavtrack: error: {path}: ")
    assert not (tmp_path / "out").exists()


def test_a_utf8_file_with_a_byte_order_mark_reads(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert Campaign.from_toml(path).runs == 4


def test_a_huge_file_is_refused_without_reading_it_all(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_bytes(b"# " + b"x" * (2 << 20) + b"\n")
    with pytest.raises(CampaignError, match=r"huge\.toml: larger than 1 MiB"):
        Campaign.from_toml(path)


def test_a_file_that_cannot_be_read_is_an_io_error(tmp_path, capsys):
    assert _cli([str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out")]) == EXIT_IO
    assert "missing.toml: No such file or directory" in _one_line(capsys.readouterr().err)
    assert _cli([str(tmp_path), "--out", str(tmp_path / "out")]) == EXIT_IO  # a directory
    _one_line(capsys.readouterr().err)


def test_the_python_form_also_needs_runs_and_params():
    with pytest.raises(CampaignError, match=r"how many runs .* and what varies"):
        Campaign()
    with pytest.raises(CampaignError, match=r"must say what varies"):
        Campaign(runs=10)
    with pytest.raises(CampaignError, match=r"must say how many runs"):
        Campaign(params={"mass_kg": uniform(2.0, 2.5)})


# --- bounded sizes and a bounded check -------------------------------------------------------


def test_runs_beyond_the_documented_limit_are_refused_naming_runs():
    with pytest.raises(CampaignError, match=rf"runs must be at most {MAX_RUNS} .*, got 1000000000000"):
        Campaign(runs=10**12, params={"mass_kg": uniform(2.0, 2.5)})
    with pytest.raises(
        CampaignError, match=rf"make 1000000 chunks, more than {MAX_CHUNKS}.*chunk_size >= 100"
    ):
        Campaign(runs=MAX_RUNS, chunk_size=1, params={"mass_kg": uniform(2.0, 2.5)})


def test_check_of_the_largest_campaign_samples_a_bounded_number_of_runs(monkeypatch):
    c = Campaign(runs=MAX_RUNS, chunk_size=MAX_RUNS // MAX_CHUNKS, params={"mass_kg": uniform(2.0, 2.5)})
    sampled = []
    original = Campaign.sample

    def counting(self, run, base=None):
        sampled.append(run)
        return original(self, run, base)

    monkeypatch.setattr(Campaign, "sample", counting)
    c.check()
    assert sampled == list(range(CHECK_RUNS))


def test_check_validates_each_distribution_over_its_whole_range():
    # No run of the sample draws these values; the edges of the distributions do.
    bad_choice = Campaign(runs=10**5, chunk_size=100, params={"target_path": choice(["static", "spiral"])})
    with pytest.raises(
        CampaignError,
        match=r"params\.target_path: choice\(\['static', 'spiral'\]\) at its choice 1 \(target_path = spiral\)",
    ):
        bad_choice.check(sample_runs=0)
    far_tail = Campaign(runs=10**5, chunk_size=100, params={"mass_kg": normal(2.2, 0.5)})
    with pytest.raises(
        CampaignError,
        match=r"params\.mass_kg: normal\(2\.2, 0\.5\) at its mean - 6 std \(mass_kg = -0\.8\): mass_kg must be",
    ):
        far_tail.check(sample_runs=0)
    high_edge = Campaign(runs=10, params={"pixel_std_px": uniform(0.0, 0.5), "mass_kg": uniform(1.0, 3.0)})
    high_edge.check(sample_runs=0)  # valid over the whole range
    both = Campaign(
        runs=10,
        params={
            "camera_rate_hz": uniform(50.0, 100.0),
            "initial_position": uniform([0.0, 0.0, -4.0], [1.0, 1.0, 1.0]),  # z > 0: below the target
        },
    )
    with pytest.raises(
        CampaignError,
        match=r"params\.initial_position: uniform.* at its high \(initial_position = \[1, 1, 1\]\): initial_position must be above",
    ):
        both.check(sample_runs=0)


def test_a_sampled_run_that_fails_names_the_run_and_the_draw():
    c = Campaign(runs=50, params={"mass_kg": normal(2.2, 1.0)}, scenario={"duration_s": 1.0})
    with pytest.raises(
        CampaignError, match=r"run \d+ \(mass_kg = -[0-9.]+\): mass_kg must be finite and > 0"
    ):
        c.check()


# --- the command line: extras, output paths, Ctrl-C -----------------------------------------


@pytest.mark.parametrize("module", ["pandas", "pyarrow"])
def test_a_missing_extra_is_one_line_naming_it(tmp_path, capsys, monkeypatch, module, no_runs):
    config = tmp_path / "c.toml"
    config.write_text(GOOD)
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    assert _cli([str(config), "--out", str(tmp_path / "out")]) == EXIT_MISSING_EXTRA
    line = _one_line(capsys.readouterr().err)
    assert 'pip install "uavtrack[campaign]"' in line
    assert module in line
    assert not (tmp_path / "out").exists()


def test_a_missing_dask_matters_only_with_a_scheduler(tmp_path, capsys, monkeypatch, no_runs):
    config = tmp_path / "c.toml"
    config.write_text(GOOD)
    pytest.importorskip("pandas", reason="without pandas the pandas message comes first")
    pytest.importorskip("pyarrow", reason="without pyarrow the pyarrow message comes first")
    monkeypatch.setitem(sys.modules, "distributed", None)
    code = _cli([str(config), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1"])
    assert code == EXIT_MISSING_EXTRA
    assert 'dask.distributed, which is not installed: pip install "uavtrack[campaign]"' in _one_line(
        capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("out", "reason"),
    [
        ("{file}/sub", "cannot create the output directory: Not a directory"),
        ("{file}", "exists and is not a directory"),
        ("/proc/uavtrack-campaign", "cannot create the output directory"),
    ],
)
def test_an_output_directory_that_cannot_be_written_fails_before_any_run(
    tmp_path, capsys, no_runs, out, reason
):
    pytest.importorskip("pandas", reason="campaigns need pandas (the campaign extra)")
    pytest.importorskip("pyarrow", reason="campaigns need pyarrow (the campaign extra)")
    config = tmp_path / "c.toml"
    config.write_text(GOOD)
    target = out.format(file=config)
    assert _cli([str(config), "--out", target, "--no-progress"]) == EXIT_IO
    line = _one_line(capsys.readouterr().err)
    assert line.startswith(f"uavtrack: error: {target}")
    assert reason in line


def test_ctrl_c_is_one_line_saying_what_is_kept_and_how_to_resume(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pandas", reason="campaigns need pandas (the campaign extra)")
    pytest.importorskip("pyarrow", reason="campaigns need pyarrow (the campaign extra)")
    from uavtrack.campaign.manifest import Store

    config = tmp_path / "c.toml"
    config.write_text(GOOD.replace("runs = 4", "runs = 6"))
    original = Store.write_chunk

    def interrupt_after_the_second(self, index, table):
        original(self, index, table)
        if index == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(Store, "write_chunk", interrupt_after_the_second)
    out = tmp_path / "out"
    assert _cli([str(config), "--out", str(out), "--no-progress"]) == EXIT_INTERRUPTED
    line = _one_line(capsys.readouterr().err)
    assert f"interrupted: 2 of 3 chunks are kept in {out}" in line
    assert f"resume with: uavtrack campaign {config} --out {out} --resume" in line
    assert not (out / "campaign.lock").exists()
    monkeypatch.setattr(Store, "write_chunk", original)
    assert _cli([str(config), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
    assert Path(out / "results.parquet").is_file()


def test_a_steady_state_window_after_the_runs_is_refused():
    from uavtrack.campaign import Campaign, CampaignError

    with pytest.raises(CampaignError, match=r"window_start_s = 100 s is not before the end of the runs"):
        Campaign(runs=2, scenario={"duration_s": 20.0}, params={"mass_kg": 2.2}, window_start_s=100.0)
