"""The ``uavtrack`` command line (run in-process through uavtrack.cli.main, once as a
subprocess)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from uavtrack import presets
from uavtrack.cli import main

PAPER_Z_D = 213.0 * math.hypot(0.2, 0.25) / 40.0

# SPEC 7, Table 2, typed in from the SPEC (not imported from the package):
# initial position -> controller -> axis -> (mean, amplitude, accuracy)
SPEC_TABLE2 = {
    (1.0, 0.8, -4.0): {
        "pd": {"x": (8.9e-4, 0.1475, 0.3209), "y": (-0.0051, 0.1360, 0.2985), "z": (-0.5211, 0.0164, 0.5495)},
        "gs-pd": {
            "x": (3.7e-4, 0.0290, 0.0628),
            "y": (1.5e-4, 0.0345, 0.0731),
            "z": (-0.1323, 0.0082, 0.1484),
        },
    },
    (1.0, 2.0, -3.0): {
        "pd": {"x": (9.0e-4, 0.1475, 0.3209), "y": (-0.0051, 0.1360, 0.2984), "z": (-0.5212, 0.0165, 0.5495)},
        "gs-pd": {
            "x": (3.7e-4, 0.0291, 0.0628),
            "y": (1.6e-4, 0.0345, 0.0731),
            "z": (-0.1324, 0.0083, 0.1485),
        },
    },
    (0.0, 0.8, -1.5): {
        "pd": {"x": (8.8e-4, 0.1475, 0.3208), "y": (-0.0052, 0.1360, 0.2985), "z": (-0.5211, 0.0164, 0.5494)},
        "gs-pd": {
            "x": (3.7e-4, 0.0290, 0.0627),
            "y": (1.6e-4, 0.0345, 0.0731),
            "z": (-0.1322, 0.0082, 0.1483),
        },
    },
}


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def check_summary(info, controller):
    assert info["scenario"] == "hover"
    assert info["controller"] == controller
    assert info["status"] == "ok"
    assert info["desired_height_m"] == pytest.approx(PAPER_Z_D, abs=1e-6)
    assert set(info["steady_state"]) == {"x", "y", "z"}
    for axis in "xyz":
        stats = info["steady_state"][axis]
        assert set(stats) >= {"mean", "amplitude", "accuracy"}
        assert stats["amplitude"] >= 0
        assert stats["accuracy"] >= abs(stats["mean"])
    assert "settling_time_s" in info
    assert info["centroid_max_px"] >= 0
    assert info["velocity_estimate_rms_mps"] < 1e-9  # noise-free hover: exact estimate


def test_run_hover_json(capsys):
    code, out, _ = run_cli(capsys, "run", "hover", "--json")
    assert code == 0
    info = json.loads(out)
    check_summary(info, "gs-pd")
    # physics: vector-switching GS-PD with the paper's mass error hangs about 0.25 m low
    assert info["steady_state"]["z"]["mean"] == pytest.approx(-0.25, abs=0.03)


def test_run_hover_pd_duration_json(capsys):
    code, out, _ = run_cli(capsys, "run", "hover", "--controller", "pd", "--duration", "30", "--json")
    assert code == 0
    info = json.loads(out)
    check_summary(info, "pd")
    assert info["duration_s"] == pytest.approx(30.0)
    # first-order mass-mismatch offset -0.521 m plus a few cm from the disturbance
    assert info["steady_state"]["z"]["mean"] == pytest.approx(-0.53, abs=0.03)


def test_run_text_output(capsys):
    code, out, _ = run_cli(capsys, "run", "hover", "--duration", "20", "--switching", "axis")
    assert code == 0
    assert "1.7048" in out
    assert "z (e_h)" in out


def test_run_tracking_seed(capsys):
    code, out, _ = run_cli(capsys, "run", "track-circle", "--duration", "20", "--seed", "5", "--json")
    assert code == 0
    info = json.loads(out)
    assert info["scenario"] == "track-circle"
    assert 0.005 < info["velocity_estimate_rms_mps"] < 0.05  # paper noise


def test_unknown_scenario(capsys):
    code, out, err = run_cli(capsys, "run", "no-such-scenario")
    assert code != 0
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert "no-such-scenario" in lines[0]
    for name in presets.PRESETS:
        assert name in lines[0]


def test_invalid_duration_is_a_clean_error(capsys):
    code, _, err = run_cli(capsys, "run", "hover", "--duration", "-5")
    assert code == 2
    assert err == "uavtrack: error: --duration must be finite and > 0, got -5\n"  # the flag, not duration_s


def test_table2_json(capsys):
    code, out, _ = run_cli(capsys, "table2", "--json", "--duration", "30")
    assert code == 0
    rows = json.loads(out)["rows"]
    keys = {
        "variant",
        "initial_position",
        "controller",
        "axis",
        "mean",
        "amplitude",
        "accuracy",
        "paper_mean",
        "paper_amplitude",
        "paper_accuracy",
    }
    for row in rows:
        assert set(row) >= keys
    paper = [r for r in rows if r["variant"] == "paper"]
    assert len(paper) == 3 * 2 * 3  # initial positions x controllers x axes
    for r in paper:
        expected = SPEC_TABLE2[tuple(r["initial_position"])][r["controller"]][r["axis"]]
        assert (r["paper_mean"], r["paper_amplitude"], r["paper_accuracy"]) == pytest.approx(expected)
    others = [r for r in rows if r["variant"] != "paper"]
    assert others, "the variants are listed too"
    assert all(r["controller"] == "gs-pd" and r["paper_mean"] is None for r in others)
    # physics of the rows: PD's vertical offset from the mass mismatch, the same from every start
    pd_z = [r["mean"] for r in paper if r["controller"] == "pd" and r["axis"] == "z"]
    assert pd_z == pytest.approx([-0.54] * 3, abs=0.03)
    axis_z = [r["mean"] for r in rows if r["variant"] == "axis" and r["axis"] == "z"]
    assert axis_z == pytest.approx([-0.136] * 3, abs=0.01)


def test_gains_prints_fail_lines(capsys):
    code, out, _ = run_cli(capsys, "gains")
    assert code == 0
    lines = out.splitlines()
    fails = [line for line in lines if "FAIL" in line]
    assert len(fails) == 7
    assert any("(26b)" in line for line in fails)
    assert not any("(27a)" in line for line in fails)
    assert any("(27a)" in line and "ok" in line for line in lines)
    assert "0.9879" in out  # rhs of (26b), h* ~ 0.99


def test_gains_json(capsys):
    code, out, _ = run_cli(capsys, "gains", "hover", "--json")
    assert code == 0
    report = json.loads(out)
    assert report["all_satisfied"] is False
    assert len(report["conditions"]) == 8


def test_subprocess_module_entry_point():
    proc = subprocess.run(
        [sys.executable, "-m", "uavtrack", "run", "hover", "--duration", "20", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["status"] == "ok"
    assert info["desired_height_m"] == pytest.approx(PAPER_Z_D, abs=1e-6)
    bad = subprocess.run(
        [sys.executable, "-m", "uavtrack", "run", "nope"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert bad.returncode != 0
    assert "hover" in bad.stderr
    assert "Traceback" not in bad.stderr
