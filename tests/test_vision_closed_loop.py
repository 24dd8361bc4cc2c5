"""The closed loop on rendered frames (camera_model = "rendered", docs/model.md §11)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cv2", reason="the rendered closed loop needs OpenCV (pip install 'uavtrack[vision]')")

import uavtrack as ut
from uavtrack import presets
from uavtrack.vision.closed_loop import rendered_summary


@pytest.mark.parametrize("name", ["hover-real", "track-circle-real"])
def test_rendered_closed_loop_converges_and_tracks_like_the_ideal_camera(name):
    rendered = ut.simulate(presets.get(name, duration_s=30, camera_model="rendered"))
    ideal = ut.simulate(presets.get(name, duration_s=30))
    assert rendered.status == "ok"
    assert not any(e["kind"] == "target_lost" for e in rendered.events)
    a, b = ut.steady_state(ideal), ut.steady_state(rendered)
    for axis in "xyz":
        assert b[axis].accuracy <= 2 * a[axis].accuracy, (axis, a[axis], b[axis])
    figures = rendered_summary(rendered)
    # the controller saw only the front end's corners; against the exact projection:
    assert figures["feature_error_px_rms"] < 0.5
    assert figures["flow_error_px_s_rms"] < 15
    assert figures["frames_all_corners_measured"] > 0.95
    # the truth is recorded beside the measurement
    assert rendered.extra["features_true_px"].shape == rendered.extra["features_measured_px"].shape


def test_cli_runs_a_rendered_scenario(capsys):
    from uavtrack import cli

    code = cli.main(["run", "hover-real", "--camera", "rendered", "--duration", "3", "--json"])
    assert code == 0
    assert '"status": "ok"' in capsys.readouterr().out


def test_rendered_occlusion_is_lost_held_over_ground_and_found_again():
    r = ut.simulate(
        presets.hover_real(
            duration_s=30, occlusion_start_s=15, occlusion_duration_s=5, camera_model="rendered"
        )
    )
    kinds = [(round(e["t"]), e["kind"]) for e in r.events]
    assert (15, "target_lost") in kinds and any(k == "target_reacquired" and t >= 20 for t, k in kinds)
    assert r.status == "ok" and not r.nan_in_commands
    i0, i1 = 1500, 2000
    assert np.hypot(*(r.position[i0 : i1 + 1, :2] - r.position[i0, :2]).T).max() < 0.5
