"""Keeping the target in view (docs/model.md §10): the visibility-aware outer loop, velocity over
ground from ground features, occlusion, and the realistic presets."""

from __future__ import annotations

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets


def _lost(result) -> int:
    return sum(e["kind"] == "target_lost" for e in result.events)


@pytest.mark.parametrize("start", presets.TABLE2_INITIAL_POSITIONS)
@pytest.mark.parametrize("controller", ["gs-pd", "pd"])
def test_table2_starts_with_a_real_camera_converge_without_losing_the_target(start, controller):
    # The realistic vehicle of hover-real from the three starts of Table 2.
    r = ut.simulate(presets.hover_real(initial_position=start, controller=controller, duration_s=40))
    assert r.status == "ok"
    assert _lost(r) == 0, r.events
    assert np.hypot(*r.rel_position_true[-1, :2]) < 0.15
    offset = -0.49 if controller == "pd" else -0.2  # the height offsets of the mass mismatch
    assert abs(r.height_error[-1] - offset) < 0.1


def test_without_keep_in_view_the_same_vehicle_loses_the_target():
    lost = [
        _lost(
            ut.simulate(
                presets.hover_real(initial_position=s, controller=c, duration_s=40, keep_in_view=False)
            )
        )
        for s in presets.TABLE2_INITIAL_POSITIONS
        for c in ("gs-pd", "pd")
    ]
    assert sum(n > 0 for n in lost) == 6, lost


def test_centred_target_keeps_table2_statistics_within_5_percent():
    # Table 2's configuration (field of view off, sigma = 1) with keep_in_view on: the loop only
    # acts when the target would leave the image, so the steady state is the paper's.
    off = ut.steady_state(ut.simulate(presets.hover()))
    on = ut.steady_state(ut.simulate(presets.hover(keep_in_view=True)))
    for axis in "xyz":
        for stat in ("amplitude", "accuracy"):
            a, b = getattr(off[axis], stat), getattr(on[axis], stat)
            assert abs(b - a) <= 0.05 * a, (axis, stat, a, b)


def test_ground_flow_gives_the_velocity_over_ground():
    r = ut.simulate(presets.hover(duration_s=5, ground_features=12, initial_velocity=(0.5, -0.3, 0.2)))
    ok = ~np.isnan(r.ground_velocity_est).any(axis=1)
    assert ok.mean() > 0.95  # a frame needs 3 ground points off the target (12 drawn)
    # noise-free, recorded at the camera instants: the least squares on exact ground flow is the
    # true velocity (the paper's (14)-(16) with the ground's velocity 0)
    np.testing.assert_allclose(r.ground_velocity_est[ok], r.velocity[ok], atol=1e-9)


def test_occlusion_hides_the_target_and_ground_flow_holds_the_position():
    r = ut.simulate(presets.hover_real(occlusion_start_s=30, occlusion_duration_s=10))
    kinds = [(round(e["t"]), e["kind"]) for e in r.events]
    assert (30, "target_lost") in kinds and (40, "target_reacquired") in kinds
    i0, i1 = 3000, 4000
    drift = np.hypot(*(r.position[i0 : i1 + 1, :2] - r.position[i0, :2]).T).max()
    assert drift < 0.5, drift
    assert r.status == "ok" and r.tracking_mode[-1] == 0
    # without ground features the same occlusion drifts further
    blind = ut.simulate(presets.hover_real(occlusion_start_s=30, occlusion_duration_s=10, ground_features=0))
    assert np.hypot(*(blind.position[i0 : i1 + 1, :2] - blind.position[i0, :2]).T).max() > 2 * drift


def test_escape_real_loses_and_reacquires_with_finite_commands():
    r = ut.simulate(presets.escape_real())
    kinds = [e["kind"] for e in r.events]
    assert kinds[0] == "target_lost" and "target_reacquired" in kinds
    assert r.status == "ok" and not r.nan_in_commands
    assert ut.analysis.drift_while_lost(r) < 1.5


@pytest.mark.parametrize("name", ["track-circle-real", "track-s-real", "track-line-real"])
def test_gs_pd_keeps_the_moving_target_in_view_for_the_whole_run(name):
    r = ut.simulate(presets.get(name))
    assert r.status == "ok" and _lost(r) == 0
    assert (r.tracking_mode == 0).all()
