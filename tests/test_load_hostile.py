"""uavtrack.load of hostile files: every malformed file raises ValueError naming the file and
what is wrong, and nothing is allocated on a header's word.

Each file is crafted here from a valid result file by rewriting its zip members, the way an
attacker (or a broken disk) would.
"""

from __future__ import annotations

import io
import json
import tracemalloc
import zipfile

import numpy as np
import pytest

import uavtrack as ut
from uavtrack.simulation import ARRAY_FIELDS


@pytest.fixture(scope="module")
def members(tmp_path_factory) -> dict[str, bytes]:
    """The raw members of a valid result file (2 s of hover: 201 samples, 4 features)."""
    path = tmp_path_factory.mktemp("valid") / "run.npz"
    ut.simulate(ut.presets.hover(duration_s=2.0)).save(path)
    with zipfile.ZipFile(path) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def npy(array: np.ndarray, allow_pickle: bool = False) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=allow_pickle)
    return buf.getvalue()


def npy_claiming(shape: tuple[int, ...], descr: str = "<f8", data: bytes = b"", version=(1, 0)) -> bytes:
    """A .npy member whose header claims ``shape`` and ``descr``, followed by ``data``."""
    buf = io.BytesIO()
    header = {"descr": descr, "fortran_order": False, "shape": shape}
    if version == (1, 0):
        np.lib.format.write_array_header_1_0(buf, header)
    else:
        np.lib.format.write_array_header_2_0(buf, header)
    return buf.getvalue() + data


def meta_of(members: dict[str, bytes]) -> dict:
    return json.loads(str(np.lib.format.read_array(io.BytesIO(members["meta.npy"]))))


def with_meta(members: dict[str, bytes], meta) -> dict[str, bytes]:
    text = meta if isinstance(meta, str) else json.dumps(meta)
    return {**members, "meta.npy": npy(np.array(text))}


def write_zip(path, members: dict[str, bytes], compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", compression=compression) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def refused(path, *fragments: str, **kwargs) -> str:
    """load(path) raises ValueError naming the file and each fragment; returns the message."""
    with pytest.raises(ValueError) as info:  # noqa: PT011 - the message is checked below
        ut.load(path, **kwargs)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_the_valid_file_loads(tmp_path, members):
    back = ut.load(write_zip(tmp_path / "ok.npz", members))
    assert len(back.t) == 201
    assert back.features_px.shape == (201, 4, 2)


def test_a_67_kb_file_claiming_1e11_samples_is_refused_without_allocating(tmp_path, members):
    bomb = {**members, "t.npy": npy_claiming((10**11,), data=b"\0" * 65536)}
    path = write_zip(tmp_path / "bomb.npz", bomb, compression=zipfile.ZIP_STORED)
    assert 60_000 < path.stat().st_size < 200_000
    tracemalloc.start()
    try:
        message = refused(path, "t has shape (100000000000,), expected (201,)")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20, f"{peak} bytes allocated for {message}"


def test_a_file_whose_meta_agrees_with_a_huge_shape_hits_the_size_limit(tmp_path, members):
    meta = meta_of(members)
    n = 10**11
    bomb = with_meta(members, {**meta, "samples": n})
    for name in ARRAY_FIELDS:
        dtype, shape = ut.export.field_layout(name, n, 4)
        bomb[f"{name}.npy"] = npy_claiming(shape, dtype.str)
    path = write_zip(tmp_path / "consistent_bomb.npz", bomb)
    tracemalloc.start()
    try:
        refused(path, "more than the limit")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20


def test_the_size_limit_is_a_parameter(tmp_path, members):
    path = write_zip(tmp_path / "ok.npz", members)
    refused(path, "more than the limit of 1000", max_bytes=1000)
    with pytest.raises(ValueError, match="max_bytes must be a positive integer"):
        ut.load(path, max_bytes=0)


def test_a_header_promising_more_data_than_the_member_holds(tmp_path, members):
    t = np.lib.format.read_array(io.BytesIO(members["t.npy"]))
    short = npy_claiming((201,), "<f8", t[:100].tobytes())
    refused(write_zip(tmp_path / "short.npz", {**members, "t.npy": short}), "t:", "truncated or padded")


def test_an_empty_file(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    refused(path, "empty")


@pytest.mark.parametrize(
    "content",
    [b"hello, world\n", b"\x89PNG\r\n\x1a\n" + bytes(200), bytes(range(256)) * 4, b"PK\x03\x04" + bytes(40)],
    ids=["text", "png", "binary", "zip-magic-only"],
)
def test_files_that_are_not_npz(tmp_path, content):
    path = tmp_path / "other.npz"
    path.write_bytes(content)
    refused(path, "not a uavtrack result file")


def test_a_plain_npy_file(tmp_path):
    path = tmp_path / "array.npz"
    path.write_bytes(npy(np.zeros(10)))
    refused(path, "not a uavtrack result file")


def test_truncated_files(tmp_path, members):
    data = write_zip(tmp_path / "full.npz", members).read_bytes()
    for cut in (1, 30, 100, len(data) // 3, len(data) // 2, len(data) - 100, len(data) - 1):
        path = tmp_path / f"cut{cut}.npz"
        path.write_bytes(data[:cut])
        refused(path)


def test_corrupt_compressed_data(tmp_path, members):
    path = write_zip(tmp_path / "full.npz", members)
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("position.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    data[start : start + 16] = bytes(16)  # damage the deflate stream of one member
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    refused(bad, "position")


def test_meta_that_is_not_json(tmp_path, members):
    refused(write_zip(tmp_path / "m.npz", with_meta(members, "{not json")), "meta is not valid JSON")


def test_deeply_nested_meta(tmp_path, members):
    deep = "[" * 200_000 + "]" * 200_000
    refused(write_zip(tmp_path / "deep.npz", with_meta(members, deep)), "nested too deeply")
    meta = meta_of(members)
    nested: object = 0
    for _ in range(500):  # within the parser's limit, but not a scenario
        nested = [nested]
    refused(write_zip(tmp_path / "deep2.npz", with_meta(members, {**meta, "scenario": nested})), "scenario")


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        (lambda m: [m], "meta must be a JSON object"),
        (lambda m: {**m, "format_version": 99}, "unsupported format_version 99"),
        (lambda m: {k: v for k, v in m.items() if k != "status"}, "meta has no 'status'"),
        (lambda m: {**m, "status": 5}, "'status' has the wrong type"),
        (lambda m: {**m, "desired_height": True}, "'desired_height' has the wrong type"),
        (lambda m: {**m, "events": [{"t": "soon"}]}, "events[0]"),
        (lambda m: {**m, "events": {"t": 1}}, "'events' has the wrong type"),
        (lambda m: {**m, "samples": -1}, "'samples' must be an integer >= 0"),
        (lambda m: {**m, "samples": 200}, "expected (200,)"),
        (lambda m: {**m, "scenario": "hover"}, "'scenario' has the wrong type"),
        (lambda m: {**m, "scenario": {**m["scenario"], "no_such_field": 1}}, "stored scenario is invalid"),
        (lambda m: {**m, "scenario": {**m["scenario"], "duration_s": -1}}, "stored scenario is invalid"),
        (
            lambda m: {**m, "scenario": {**m["scenario"], "target_points": [[0, 0, 0]] * 3}},
            "expected (201, 3, 2)",
        ),
    ],
)
def test_bad_metadata(tmp_path, members, change, fragment):
    path = write_zip(tmp_path / "meta.npz", with_meta(members, change(meta_of(members))))
    refused(path, fragment)


def test_meta_of_the_wrong_kind(tmp_path, members):
    refused(write_zip(tmp_path / "m1.npz", {**members, "meta.npy": npy(np.zeros(3))}), "0-d unicode array")
    refused(
        write_zip(tmp_path / "m2.npz", {**members, "meta.npy": npy(np.array(["{}", "{}"]))}), "0-d unicode"
    )
    huge = npy_claiming((), "<U100000000")
    refused(write_zip(tmp_path / "m3.npz", {**members, "meta.npy": huge}), "meta needs 400000000 bytes")


@pytest.mark.parametrize(
    ("array", "fragment"),
    [
        (np.zeros(201, dtype=np.float32), "t has dtype float32, expected float64"),
        (np.arange(201), "t has dtype int64, expected float64"),
        (np.array(["0.0"] * 201), "t has dtype <U3, expected float64"),
        (np.zeros(201, dtype=">f8"), "t has dtype >f8, expected float64"),
        (np.zeros((201, 1)), "t has shape (201, 1), expected (201,)"),
        (np.zeros(201, dtype=object), "t holds Python objects"),
    ],
    ids=["float32", "int", "str", "big-endian", "2d", "object"],
)
def test_arrays_of_the_wrong_dtype_or_shape(tmp_path, members, array, fragment):
    data = npy(array, allow_pickle=array.dtype.hasobject)
    refused(write_zip(tmp_path / "dtype.npz", {**members, "t.npy": data}), fragment)


def test_an_object_array_is_refused_before_unpickling(tmp_path, members):
    class Boom:
        def __reduce__(self):
            return (pytest.fail, ("unpickled a hostile object",))

    data = npy(np.array([Boom()] * 201, dtype=object), allow_pickle=True)
    refused(
        write_zip(tmp_path / "pickle.npz", {**members, "thrust.npy": data}), "thrust holds Python objects"
    )


def test_bad_npy_headers(tmp_path, members):
    refused(write_zip(tmp_path / "h1.npz", {**members, "t.npy": b"\x93NUMPY\x03\x00" + bytes(20)}), "version")
    refused(write_zip(tmp_path / "h2.npz", {**members, "t.npy": b"not an npy at all"}), "t.npy")
    garbage = b"\x93NUMPY\x01\x00" + (20).to_bytes(2, "little") + b"{'descr': ]]]]]]]]]\n"
    refused(write_zip(tmp_path / "h3.npz", {**members, "t.npy": garbage}), "malformed .npy header")
    long = b"\x93NUMPY\x02\x00" + (2**31).to_bytes(4, "little")
    refused(write_zip(tmp_path / "h4.npz", {**members, "t.npy": long}), ".npy header of 2147483648 bytes")
    v2 = npy_claiming((201,), "<f8", bytes(201 * 8), version=(2, 0))
    assert len(ut.load(write_zip(tmp_path / "v2.npz", {**members, "t.npy": v2})).t) == 201


def test_missing_members(tmp_path, members):
    refused(
        write_zip(tmp_path / "nometa.npz", {k: v for k, v in members.items() if k != "meta.npy"}), "no 'meta'"
    )
    partial = {k: v for k, v in members.items() if k not in ("thrust.npy", "torque.npy")}
    refused(write_zip(tmp_path / "partial.npz", partial), "missing fields thrust, torque")


def test_a_file_from_before_the_sample_count_was_recorded(tmp_path, members):
    meta = meta_of(members)
    del meta["samples"]
    back = ut.load(write_zip(tmp_path / "old.npz", with_meta(members, meta)))
    assert len(back.t) == 201
    short = with_meta({**members, "t.npy": npy(np.zeros(10))}, meta)
    refused(write_zip(tmp_path / "old_bad.npz", short), "position has shape (201, 3), expected (10, 3)")


def test_an_encrypted_member(tmp_path, members):
    path = write_zip(tmp_path / "enc.npz", members)
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
    for info in infos:  # set the "encrypted" flag bit in every local and central header
        data[info.header_offset + 6] |= 1
    cd = data.find(b"PK\x01\x02")
    while cd != -1:
        data[cd + 8] |= 1
        cd = data.find(b"PK\x01\x02", cd + 4)
    bad = tmp_path / "encrypted.npz"
    bad.write_bytes(bytes(data))
    refused(bad)


def test_a_directory_or_a_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        ut.load(tmp_path / "nothing.npz")
    with pytest.raises(IsADirectoryError):
        ut.load(tmp_path)
