"""Failure behaviour (issue 7): lost targets, sensor faults, gating; never a NaN command."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets
from uavtrack.cli import main


def _finite_flight(r: ut.SimulationResult) -> None:
    assert not r.nan_in_commands
    for name in ("position", "velocity", "attitude", "body_rates", "thrust", "torque", "attitude_cmd"):
        assert np.isfinite(getattr(r, name)).all(), name


def test_escape_target_is_lost_and_reacquired():
    r = ut.simulate(presets.escape())
    assert r.ok, r.message
    kinds = [e["kind"] for e in r.events]
    assert kinds[0] == "target_lost"
    assert "target_reacquired" in kinds
    assert kinds[-1] == "target_reacquired"
    lost_at = r.events[0]["t"]
    assert lost_at > presets.escape().escape_start_s  # lost because the target ran
    assert set(np.unique(r.tracking_mode)) == {0, 1, 2}  # tracking, hold, search
    _finite_flight(r)
    # Estimates are NaN exactly where the target is not tracked.
    assert np.isnan(r.rel_position_est[r.tracking_mode != 0]).all()
    assert np.isfinite(r.rel_position_est[r.tracking_mode == 0]).all()
    # Back above the stopped target at the end.
    assert np.linalg.norm(r.rel_position_true[-1, :2]) < 0.2


def test_search_climbs_at_the_bounded_rate():
    # Never sees the target (field of view on, target far away): levels, keeps yaw, climbs.
    r = ut.simulate(presets.escape(initial_position=(20.0, 0.0, -2.0), duration_s=10.0, disturbance="none"))
    assert r.status == "target_lost"
    assert (r.tracking_mode == 2).all()
    climb = -np.diff(r.position[:, 2]) / np.diff(r.t)
    assert climb[-200:].mean() == pytest.approx(r.scenario.loss_climb_rate_mps, rel=0.1)
    assert np.abs(r.attitude_cmd[:, :2]).max() == 0.0
    assert np.allclose(r.attitude_cmd[:, 2], r.scenario.yaw_setpoint_rad)
    _finite_flight(r)


FAULTS = {
    "frame drops": {"frame_drop_probability": 0.3},
    "camera latency": {"camera_latency_s": 0.05},
    "NaN features": {"feature_nan_probability": 0.2},
    "outlier features": {"feature_outlier_probability": 0.2, "feature_outlier_px": 60.0},
    "altimeter spikes": {"altimeter_spike_probability": 0.2, "altimeter_spike_m": 3.0},
    "altimeter dropouts": {"altimeter_dropout_probability": 0.2},
    "gyro bias": {"gyro_bias_rad_s": (0.01, -0.01, 0.005)},
    "everything": {
        "frame_drop_probability": 0.1,
        "camera_latency_s": 0.02,
        "feature_nan_probability": 0.05,
        "feature_outlier_probability": 0.05,
        "altimeter_spike_probability": 0.05,
        "altimeter_dropout_probability": 0.05,
        "gyro_bias_rad_s": (0.005, 0.005, 0.0),
    },
}


@pytest.mark.parametrize("name", list(FAULTS))
def test_each_fault_leaves_a_finite_trajectory_and_a_readable_status(name):
    r = ut.simulate(presets.hover(duration_s=30.0, seed=5, **FAULTS[name]))
    _finite_flight(r)
    assert r.status in {"ok", "target_lost"}
    assert r.message
    # The controller still holds the vehicle near the target.
    assert np.abs(r.rel_position_true[-500:, :2]).max() < 0.5


def test_faults_are_recorded_as_rejections():
    r = ut.simulate(
        presets.hover(
            duration_s=10.0,
            feature_outlier_probability=0.2,
            altimeter_spike_probability=0.2,
            frame_drop_probability=0.2,
            seed=3,
        )
    )
    assert r.features_rejected.sum() > 0
    assert r.height_rejected.any()
    assert r.frame_dropped.any()
    clean = ut.simulate(presets.hover(duration_s=10.0))
    assert clean.features_rejected.sum() == 0
    assert not clean.height_rejected.any()
    assert not clean.frame_dropped.any()


def test_outliers_are_gated_not_flown():
    # Gated, an outlier frame loses one corner: the 3-corner centroid is biased by up to about
    # 0.07 m (docs/model.md §4.4, visible subset), so the flight moves by under 0.1 m. Ungated (the jump
    # gate opened wide), the 60 px outliers move it more than twice as much.
    gated = ut.simulate(presets.hover(duration_s=20.0, feature_outlier_probability=0.1, seed=2))
    clean = ut.simulate(presets.hover(duration_s=20.0))
    wide = ut.simulate(
        presets.hover(duration_s=20.0, feature_outlier_probability=0.1, seed=2, gate_max_feature_jump_px=1e6)
    )
    err = lambda r: np.abs(r.rel_position_true[-1000:] - clean.rel_position_true[-1000:]).max()  # noqa: E731
    assert err(gated) < 0.12
    assert err(wide) > 2 * err(gated)


def test_same_seed_same_faults():
    a = ut.simulate(presets.hover(duration_s=5.0, seed=9, **FAULTS["everything"]))
    b = ut.simulate(presets.hover(duration_s=5.0, seed=9, **FAULTS["everything"]))
    assert np.array_equal(a.position, b.position)
    assert a.events == b.events


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("frame_drop_probability", 1.5),
        ("camera_latency_s", -0.1),
        ("feature_nan_probability", -0.1),
        ("loss_climb_rate_mps", 0.0),
        ("loss_hold_time_s", -1.0),
        ("gate_max_feature_jump_px", 0.0),
    ],
)
def test_fault_and_supervisor_fields_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        presets.hover(**{field: value})


def test_cli_escape_json(capsys):
    assert main(["run", "escape", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nan_in_commands"] is False
    assert out["status"] == "ok"
    kinds = [e["kind"] for e in out["events"]]
    assert "target_lost" in kinds
    assert "target_reacquired" in kinds
