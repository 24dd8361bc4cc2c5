"""The ``uavtrack`` command line (run in-process through uavtrack.cli.main, once as a
subprocess)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets
from uavtrack.analysis import SETTLING_RIPPLE_MARGIN, settling
from uavtrack.cli import main

PAPER_Z_D = 213.0 * math.hypot(0.2, 0.25) / 40.0

# docs/model.md §7, Table 2, typed in from docs/model.md (not imported from the package):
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


def test_set_changes_fields_with_python_semantics(capsys):
    # With the true mass equal to the nominal 2.1 kg, PD's -0.52 m offset (a mass error of
    # 0.145 kg: -(m - m_bar) g / (K_Pz m_bar)) disappears, leaving the disturbance's few cm.
    code, out, _ = run_cli(
        capsys, "run", "hover", "--controller", "pd", "--duration", "30", "--set", "mass_kg=2.1", "--json"
    )
    assert code == 0
    assert abs(json.loads(out)["steady_state"]["z"]["mean"]) < 0.05
    code, out, _ = run_cli(
        capsys,
        "run",
        "hover",
        "--duration",
        "2",
        "--set",
        "initial_position=0.5,-0.25,-3",
        "--set",
        "enforce_fov=off",
        "--set",
        "notes=from the command line",
        "--set",
        "target_points=0.2,0.25,0;-0.2,0.25,0;-0.2,-0.25,0",
        "--json",
    )
    assert code == 0
    # three corners of the rectangle: z_d follows the target's own size (eq. 13)
    assert json.loads(out)["desired_height_m"] != pytest.approx(PAPER_Z_D, abs=1e-3)


def test_presets_lists_what_each_changes_from_hover(capsys):
    code, out, _ = run_cli(capsys, "presets", "--json")
    assert code == 0
    listing = json.loads(out)
    assert list(listing) == list(presets.PRESETS)
    hover = presets.hover()
    for name, entry in listing.items():
        assert entry["description"]
        assert "\n" not in entry["description"]
        changes = {k: v[1] for k, v in entry["changes_from_hover"].items()}
        # applying the listed changes to hover gives the preset back, field for field
        assert presets.hover(**changes, name=name) == presets.get(name), name
        for field, (before, _) in entry["changes_from_hover"].items():
            assert hover.to_dict()[field] == before
    assert listing["hover"]["changes_from_hover"] == {}
    assert listing["hover-sigma08"]["changes_from_hover"]["sigma"] == [1.0, 0.8]
    code, text, _ = run_cli(capsys, "presets")
    assert code == 0
    assert "sigma=0.8" in text
    assert "enforce_fov=true" in text  # in the syntax --set takes


def test_gains_strict_fails_when_a_condition_fails(capsys):
    code, out, _ = run_cli(capsys, "gains", "--strict")
    assert code == 1  # the paper's own gains violate seven of the eight conditions
    assert "the theorems do not cover these gains" in out
    code, _, _ = run_cli(capsys, "gains", "--strict", "--json")
    assert code == 1


def test_figures_help_has_text(capsys):
    with pytest.raises(SystemExit):
        main(["figures", "--help"])
    out = capsys.readouterr().out
    assert "Figs. 5-17" in out
    assert "--no-progress" in out
    assert "resolution" in out


def test_figures_draw_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path, capsys, monkeypatch):
    from uavtrack import figures

    table = figures._figure_table()
    small = {k: table[k] for k in ("fig05_hover_translation", "fig09_hover_centroid_pd")}
    monkeypatch.setattr(figures, "_figure_table", lambda: small)
    for argv in (["figures", str(tmp_path / "a")], ["figures", "--no-progress", str(tmp_path / "b")]):
        code, out, err = run_cli(capsys, *argv)
        assert code == 0
        assert err == ""  # capsys' stderr is not a terminal: no bar, no carriage returns
        assert out.count("wrote ") == 2


def test_settling_time_under_a_ripple(capsys):
    code, out, _ = run_cli(capsys, "run", "hover")
    assert code == 0
    line = next(line for line in out.splitlines() if line.startswith("settling time"))
    assert not line.startswith("settling time: never")
    assert "the ripple exceeds 0.05 m, so the error never stays below that" in line
    assert "sensor noise is off in this preset" in out

    result = ut.simulate(presets.hover())
    s = settling(result)
    horizontal = np.hypot(result.rel_position_true[:, 0], result.rel_position_true[:, 1])
    second_half = result.t >= 30.0
    assert s.relative
    assert s.ripple_m == pytest.approx(horizontal[second_half].max())
    assert s.ripple_m > 0.05  # the disturbance ripple: no run settles inside 0.05 m
    assert s.band_m == pytest.approx(SETTLING_RIPPLE_MARGIN * s.ripple_m)
    after = result.t >= s.time_s
    assert (horizontal[after] < s.band_m).all()
    assert horizontal[np.flatnonzero(after)[0] - 1] >= s.band_m
    assert 2.0 < s.time_s < 30.0  # the transient, not the end of the run


def test_settling_time_without_a_ripple_uses_the_fixed_band(capsys):
    # exact model, no disturbance: the error decays to nothing and the 0.05 m band applies
    result = ut.simulate(presets.hover_sigma08(duration_s=30.0))
    s = settling(result)
    assert not s.relative
    assert s.band_m == 0.05
    horizontal = np.hypot(result.rel_position_true[:, 0], result.rel_position_true[:, 1])
    assert (horizontal[result.t >= s.time_s] < 0.05).all()
    code, out, _ = run_cli(capsys, "run", "track-circle", "--duration", "20")
    assert code == 0
    assert "sensor noise is off" not in out  # the tracking presets carry the paper's noise


def test_run_plot_writes_both_controllers_figures(tmp_path, capsys):
    out_dir = tmp_path / "out" / "deeper"
    code, out, _ = run_cli(capsys, "run", "hover", "--duration", "4", "--plot", str(out_dir))
    assert code == 0
    names = sorted(p.name for p in out_dir.iterdir())
    per_run = ("translation", "rotation", "centroid")
    expected = sorted(
        [f"hover_{c}_{k}.png" for c in ("gs-pd", "pd") for k in per_run]
        + ["hover_errors.png", "hover_comparison.png"]
    )
    assert names == expected
    for name in names:
        assert (out_dir / name).read_bytes().startswith(b"\x89PNG")
        assert f"wrote {out_dir / name}" in out
