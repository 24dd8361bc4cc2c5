"""Cross-check of the compiled core against the independent NumPy closed loop.

bench/numpy_baseline.py re-implements the whole closed loop (plant, camera, metrology,
velocity estimation, both loops, step order) from the model document (now docs/model.md) and the paper, without reading the
C++ sources. Noise-free, both follow the same arithmetic up to operation order, so they must
agree to rounding: the tolerances below (1e-9 m, 1e-10 rad, ...) are about four orders of
magnitude above the observed differences (~1e-13) and far below any modelling difference
(a changed sign, gain, stage time or step order shows up at 1e-4 or more).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import uavtrack
from uavtrack import presets

_BASELINE_PATH = Path(__file__).parents[1] / "bench" / "numpy_baseline.py"


def _load_baseline():
    spec = importlib.util.spec_from_file_location("uavtrack_numpy_baseline", _BASELINE_PATH)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


nb = _load_baseline()

NOISE_FREE = {"pixel_std_px": 0.0, "flow_std_px_s": 0.0, "gyro_std_rad_s": 0.0}

CASES = {
    "hover-gs-pd": lambda: presets.hover(duration_s=3.0),
    "hover-pd": lambda: presets.hover(controller="pd", duration_s=3.0),
    "hover-pd-1-2-3": lambda: presets.hover(controller="pd", initial_position=(1, 2, -3), duration_s=3.0),
    "track-circle-gs-pd": lambda: presets.track_circle(duration_s=4.0, **NOISE_FREE),
    # other rates exercise the step order (camera, attitude and record instants differ)
    "hover-multirate": lambda: presets.hover(
        duration_s=1.0, camera_rate_hz=50.0, attitude_rate_hz=500.0, record_rate_hz=1000.0
    ),
}

# Absolute tolerances per recorded quantity (units of the quantity).
TOLERANCES = {
    "position": 1e-9,  # m
    "velocity": 1e-9,  # m/s
    "attitude": 1e-10,  # rad
    "body_rates": 1e-9,  # rad/s
    "rel_position_est": 1e-9,  # m
    "rel_velocity_est": 1e-9,  # m/s
    "thrust": 1e-9,  # N
    "torque": 1e-11,  # N m
    "attitude_cmd": 1e-10,  # rad
    "target_position": 1e-12,  # m
    "target_velocity": 1e-12,  # m/s
    "centroid_px": 1e-7,  # px
    "radius_px": 1e-7,  # px
}


@pytest.fixture(scope="module", params=list(CASES))
def pair(request):
    scenario = CASES[request.param]()
    return scenario, uavtrack.simulate(scenario), nb.simulate_numpy(scenario)


def test_same_run_length_and_instants(pair):
    _, core, base = pair
    assert core.status == "ok"
    assert base["status"] == "ok"
    assert len(core.t) == len(base["t"])
    np.testing.assert_array_equal(core.t, base["t"])
    assert base["desired_height"] == pytest.approx(core.desired_height, abs=1e-12)


@pytest.mark.parametrize("key", list(TOLERANCES))
def test_agrees_with_core(pair, key):
    _, core, base = pair
    got, want = base[key], getattr(core, key)
    assert got.shape == want.shape
    diff = float(np.max(np.abs(got - want)))
    assert diff <= TOLERANCES[key], f"{key}: max |numpy - core| = {diff:.3e}"


def test_switching_states_agree(pair):
    _, core, base = pair
    np.testing.assert_array_equal(base["switching_outer"], core.switching_outer)
    np.testing.assert_array_equal(base["switching_inner"], core.switching_inner)


def test_runs_are_not_trivial(pair):
    """The comparison means something only if the vehicle actually moves and the loops act."""
    _, core, _ = pair
    travel = np.max(np.linalg.norm(core.position - core.position[0], axis=1))
    assert travel > 0.1
    assert np.ptp(core.attitude_cmd[:, 0]) > 1e-3


@pytest.mark.parametrize(
    "overrides",
    [
        {"pixel_std_px": 0.5},
        {"gyro_std_rad_s": 0.01},
        {"actuator": "rotors"},
        {"height_mode": "constant"},
        {"switching": "axis"},
    ],
)
def test_rejects_unsupported_scenarios(overrides):
    with pytest.raises(ValueError, match="numpy baseline"):
        nb.simulate_numpy(presets.hover(duration_s=0.1, **overrides))
