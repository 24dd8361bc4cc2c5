"""Export: NPZ round trip of every field, CSV columns and units, strict-JSON dicts."""

from __future__ import annotations

import csv
import dataclasses
import errno
import json

import numpy as np
import pytest

import uavtrack as ut
from uavtrack.export import CSV_COLUMNS
from uavtrack.simulation import ARRAY_FIELDS


@pytest.fixture(scope="module")
def noisy_run():
    # Noise and the field of view make NaN entries and non-trivial values in every channel.
    return ut.simulate(ut.presets.track_line(duration_s=3.0, seed=7))


def test_npz_round_trip_is_exact(tmp_path, noisy_run):
    path = noisy_run.save(tmp_path / "run.npz")
    back = ut.load(path)
    for name in ARRAY_FIELDS:
        a, b = getattr(noisy_run, name), getattr(back, name)
        assert a.dtype == b.dtype, name
        assert a.shape == b.shape, name
        assert np.array_equal(a, b, equal_nan=True), name
    assert back.desired_height == noisy_run.desired_height
    assert (back.status, back.message) == (noisy_run.status, noisy_run.message)
    assert back.scenario == noisy_run.scenario
    assert back.scenario.max_thrust_N == float("inf")


def test_loaded_result_simulates_again_identically(tmp_path, noisy_run):
    back = ut.load(noisy_run.save(tmp_path / "run.npz"))
    again = ut.simulate(back.scenario)
    assert np.array_equal(again.position, noisy_run.position)


def test_load_rejects_foreign_files(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(ValueError, match="not a uavtrack result file"):
        ut.load(path)


def test_csv_columns_and_units(tmp_path, noisy_run):
    path = noisy_run.to_csv(tmp_path / "run.csv")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    n = noisy_run.features_px.shape[1]
    expected_width = sum(
        len(components) * (n if field.endswith("features_px") else 1)
        for field, (_, components) in CSV_COLUMNS.items()
    )
    assert len(header) == expected_width
    assert len(body) == len(noisy_run.t)
    assert header[0] == "t [s]"
    assert "position_z [m]" in header
    assert "features_px_3_n [px]" in header
    assert "torque_y [N m]" in header
    assert all(h.endswith("]") and " [" in h for h in header)
    table = np.array(body, dtype=float)
    np.testing.assert_array_equal(table[:, header.index("t [s]")], noisy_run.t)
    np.testing.assert_array_equal(table[:, header.index("position_y [m]")], noisy_run.position[:, 1])
    np.testing.assert_array_equal(table[:, header.index("height_error [m]")], noisy_run.height_error)
    np.testing.assert_array_equal(
        table[:, header.index("virtual_features_px_2_u [px]")], noisy_run.virtual_features_px[:, 2, 0]
    )


def test_to_dict_is_strict_json(noisy_run):
    d = noisy_run.to_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert set(ARRAY_FIELDS) <= set(back)
    np.testing.assert_array_equal(np.array(back["position"]), noisy_run.position)
    assert back["scenario"]["name"] == "track-line"


def test_every_time_series_field_has_a_csv_layout():
    # export knows the file layout, simulation the fields: the two lists must be one
    assert tuple(CSV_COLUMNS) == ARRAY_FIELDS


def _failing_after(real, calls: int):
    """``real`` that raises "disk full" on its ``calls``-th call, after writing some bytes."""
    count = {"n": 0}

    def wrapper(*args, **kwargs):
        count["n"] += 1
        if count["n"] == calls:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    return wrapper


def test_a_save_that_fails_midway_leaves_the_old_file_byte_identical(tmp_path, noisy_run, monkeypatch):
    path = noisy_run.save(tmp_path / "keep.npz")
    before = path.read_bytes()
    other = ut.simulate(ut.presets.hover(duration_s=1.0))
    # the disk fills up while the fifth array is being written
    monkeypatch.setattr(np.lib.format, "write_array", _failing_after(np.lib.format.write_array, 5))
    with pytest.raises(OSError, match="No space left"):
        other.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.npz"]  # the temporary file is gone
    assert np.array_equal(ut.load(path).position, noisy_run.position)


def test_an_unserialisable_value_leaves_the_old_file_byte_identical(tmp_path, noisy_run):
    path = noisy_run.save(tmp_path / "keep.npz")
    before = path.read_bytes()
    bad = dataclasses.replace(noisy_run, events=[{"t": 0.0, "kind": object()}])
    with pytest.raises(TypeError):
        bad.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.npz"]


def test_a_csv_that_fails_midway_leaves_the_old_file_byte_identical(tmp_path, noisy_run, monkeypatch):
    path = noisy_run.to_csv(tmp_path / "keep.csv")
    before = path.read_bytes()
    real = np.savetxt

    def half_then_full(fname, table, **kwargs):
        real(fname, table[:3], **kwargs)  # a few rows reach the disk, then it is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", half_then_full)
    with pytest.raises(OSError, match="No space left"):
        ut.simulate(ut.presets.hover(duration_s=1.0)).to_csv(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.csv"]


def test_a_save_through_a_symlink_replaces_the_target_not_the_link(tmp_path, noisy_run):
    target = noisy_run.save(tmp_path / "real.npz")
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    ut.simulate(ut.presets.hover(duration_s=1.0)).save(link)
    assert link.is_symlink()
    assert len(ut.load(target).t) == 101


def test_a_save_to_a_device_writes_in_place(noisy_run):
    import os
    import stat

    noisy_run.save("/dev/null")
    noisy_run.to_csv("/dev/null")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # still the device, not a regular file
