"""Export of simulation results: NPZ round trip, flat CSV time series, JSON-ready dicts.

This module knows the file formats, not the simulation: it works on any object with the
time-series fields of :data:`CSV_COLUMNS` (``uavtrack.SimulationResult``) and never imports
``uavtrack.simulation``, which builds results from :func:`read` (``uavtrack.load``).
Every file is written through ``uavtrack._io.atomic_path``.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import tokenize
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack import _core
from uavtrack._io import atomic_path, fsync_regular
from uavtrack.scenario import Scenario

FORMAT_VERSION = 1

_OUTPUTS = _core.output_schema()  # the core's output registry (cpp/src/recorder.cpp)

# field -> (unit, component names); features are expanded per feature index.
CSV_COLUMNS: dict[str, tuple[str, tuple[str, ...]]] = {
    row["name"]: (row["unit"], tuple(row["components"].split(",")) if row["components"] else ("",))
    for row in _OUTPUTS
}
"""Units and component names of every time-series field, in CSV column order (from the core's
output registry)."""

MAX_LOAD_BYTES = 4 * 2**30
"""Default limit on the array data :func:`read` accepts from one file: 4 GiB. A result
holds 502 bytes per recorded sample with 4 target features (3.0 MB per simulated minute at
the default 100 Hz), so the limit is about 24 simulated hours; the ``max_bytes`` argument
of :func:`uavtrack.load` raises or lowers it."""

MAX_META_BYTES = 16 * 2**20
"""Limit on the JSON metadata of a result file (the scenario and the events)."""

_MAX_HEADER_BYTES = 2**16  # NumPy writes .npy headers of a few hundred bytes
_MAX_MEMBERS = 1024

_DTYPES: dict[str, np.dtype] = {row["name"]: np.dtype(row["dtype"]) for row in _OUTPUTS}
"""dtype of every time-series field (from the core's output registry)."""
_WIDTHS: dict[str, int] = {row["name"]: int(row["width"]) for row in _OUTPUTS}


def field_layout(name: str, samples: int, features: int) -> tuple[np.dtype, tuple[int, ...]]:
    """dtype and shape of the time-series field ``name`` for ``samples`` samples of
    ``features`` target features (the layout :func:`read` expects)."""
    _, components = CSV_COLUMNS[name]
    if _WIDTHS[name] == 0:  # one (u, n) pair per feature
        shape: tuple[int, ...] = (samples, features, len(components))
    elif components == ("",):
        shape = (samples,)
    else:
        shape = (samples, len(components))
    return _DTYPES[name], shape


def save(result: Any, path: str | Path) -> Path:
    """Write ``result`` (a :class:`uavtrack.SimulationResult`) to a compressed NPZ file: every
    time-series field of :data:`CSV_COLUMNS`, the scalars and the scenario. The file is
    written under a temporary name and renamed into place (``uavtrack._io.atomic_path``), so
    a save that fails leaves any previous file at ``path`` as it was."""
    path = Path(path)
    missing = [name for name in CSV_COLUMNS if getattr(result, name) is None]
    if missing:
        raise ValueError(
            f"save needs every output recorded; this result was run without {', '.join(missing)} "
            "(simulate(..., outputs=None) records all)"
        )
    arrays = {name: np.asarray(getattr(result, name)) for name in CSV_COLUMNS}
    meta = {
        "format_version": FORMAT_VERSION,
        "samples": len(arrays["t"]),
        "desired_height": result.desired_height,
        "status": result.status,
        "message": result.message,
        "scenario": result.scenario.to_dict(),
        "events": result.events,
    }
    text = json.dumps(meta)  # before any file is touched: an unserialisable value fails here
    with atomic_path(path) as tmp, tmp.open("wb") as f:
        if stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            np.savez_compressed(f, **arrays, meta=np.array(text))
        else:  # a device or a pipe: zipfile needs a stream whose tell() it can trust
            buffer = io.BytesIO()
            np.savez_compressed(buffer, **arrays, meta=np.array(text))
            f.write(buffer.getvalue())
        f.flush()
        fsync_regular(f)
    return path


class _Bad(Exception):
    """Internal: a malformed result file; :func:`read` re-raises it as ValueError."""


# What reading a damaged zip member can raise: bad CRC or header (BadZipFile), a corrupt
# deflate stream (zlib.error), a stream that ends early (EOFError), NumPy's own checks
# (ValueError), encryption (RuntimeError) and unknown compression methods (NotImplementedError).
_MEMBER_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, RuntimeError, NotImplementedError)


def _npy_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[np.dtype, tuple[int, ...], int]:
    """(dtype, shape, header length) of the .npy member ``info``, reading only its header."""
    try:
        with zf.open(info) as f:
            version = np.lib.format.read_magic(f)
            if version not in ((1, 0), (2, 0)):
                raise _Bad(f"{info.filename}: unsupported .npy format version {version}")
            size_bytes = f.read(2 if version == (1, 0) else 4)
            if len(size_bytes) != (2 if version == (1, 0) else 4):
                raise _Bad(f"{info.filename}: the .npy header is truncated")
            header_len = int.from_bytes(size_bytes, "little")
            if header_len > _MAX_HEADER_BYTES:
                raise _Bad(
                    f"{info.filename}: .npy header of {header_len} bytes (at most {_MAX_HEADER_BYTES})"
                )
            header = f.read(header_len)
            if len(header) != header_len:
                raise _Bad(f"{info.filename}: the .npy header is truncated")
    except _MEMBER_ERRORS as exc:
        raise _Bad(f"{info.filename}: unreadable .npy header ({exc})") from exc
    prefix = np.lib.format.magic(*version) + size_bytes
    stream = io.BytesIO(prefix + header)  # the header alone, so NumPy never reads the data
    np.lib.format.read_magic(stream)
    try:
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
    except (ValueError, SyntaxError, TypeError, tokenize.TokenError) as exc:
        raise _Bad(f"{info.filename}: malformed .npy header ({exc})") from exc
    return dtype, tuple(shape), len(prefix) + header_len


def _check_member(
    zf: zipfile.ZipFile, info: zipfile.ZipInfo, dtype: np.dtype, shape: tuple[int, ...], limit: int
) -> int:
    """Check the header of ``info`` against the expected dtype and shape before reading any
    data; returns the size of its data (bytes)."""
    name = info.filename[: -len(".npy")]
    found_dtype, found_shape, header_len = _npy_header(zf, info)
    if found_dtype.hasobject:
        raise _Bad(f"{name} holds Python objects (dtype {found_dtype}); result files hold numbers only")
    if found_shape != shape:
        raise _Bad(f"{name} has shape {found_shape}, expected {shape}")
    if found_dtype != dtype:
        raise _Bad(f"{name} has dtype {found_dtype}, expected {dtype}")
    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if nbytes > limit:
        raise _Bad(f"{name} needs {nbytes} bytes, more than the limit of {limit}")
    if info.file_size != header_len + nbytes:
        raise _Bad(
            f"{name}: the member holds {info.file_size - header_len} bytes of data, its header "
            f"promises {nbytes} (truncated or padded)"
        )
    return nbytes


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> np.ndarray:
    try:
        with zf.open(info) as f:
            return np.lib.format.read_array(f, allow_pickle=False)
    except _MEMBER_ERRORS as exc:
        raise _Bad(f"{info.filename[: -len('.npy')]} is corrupt ({exc})") from exc


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _parse_meta(text: str) -> dict[str, Any]:
    try:
        meta = json.loads(text)
    except RecursionError as exc:
        raise _Bad("meta is nested too deeply to be a uavtrack result's metadata") from exc
    except ValueError as exc:
        raise _Bad(f"meta is not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise _Bad(f"meta must be a JSON object, got {type(meta).__name__}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise _Bad(
            f"unsupported format_version {meta.get('format_version')!r} (this version reads {FORMAT_VERSION})"
        )
    expected = {"desired_height": _is_number, "status": str, "message": str, "scenario": dict, "events": list}
    for key, kind in expected.items():
        if key not in meta:
            raise _Bad(f"meta has no {key!r}")
        ok = kind(meta[key]) if kind is _is_number else isinstance(meta[key], kind)
        if not ok:
            raise _Bad(f"meta {key!r} has the wrong type ({type(meta[key]).__name__})")
    for i, event in enumerate(meta["events"]):
        if not (
            isinstance(event, dict) and _is_number(event.get("t")) and isinstance(event.get("kind"), str)
        ):
            raise _Bad(f"meta events[{i}] must be {{'t': seconds, 'kind': str}}, got {event!r}"[:200])
    samples = meta.get("samples")
    if samples is not None and (not isinstance(samples, int) or isinstance(samples, bool) or samples < 0):
        raise _Bad(f"meta 'samples' must be an integer >= 0, got {samples!r}")
    return meta


def read(
    path: str | Path, fields: Sequence[str] | None = None, *, max_bytes: int = MAX_LOAD_BYTES
) -> tuple[dict[str, np.ndarray], dict[str, Any], Scenario]:
    """Read and check a result file written by :func:`save`: ``(arrays, meta, scenario)``.

    Nothing is trusted before it is checked. The metadata (JSON, at most
    :data:`MAX_META_BYTES`) is read first. Then the header of every array is checked
    against the sample count recorded there and the scenario's number of target points
    (dtype and shape exactly, no Python objects, the data present in full, at most
    ``max_bytes`` in all) before any array is read. Every malformed file (empty, truncated,
    not a zip archive, corrupt, missing or unexpected members, wrong shapes or dtypes, bad
    metadata) raises ValueError naming the file and what is wrong; a file that cannot be
    opened raises OSError."""
    fields = tuple(CSV_COLUMNS) if fields is None else tuple(fields)
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes <= 0:
        raise ValueError(f"max_bytes must be a positive integer, got {max_bytes!r}")
    try:
        return _read(Path(path), fields, max_bytes)
    except _Bad as exc:
        raise ValueError(f"{path}: {exc}") from exc.__cause__


def _read(
    path: Path, fields: tuple[str, ...], max_bytes: int
) -> tuple[dict[str, np.ndarray], dict[str, Any], Scenario]:
    with path.open("rb") as f:
        if os.fstat(f.fileno()).st_size == 0:
            raise _Bad("the file is empty (0 bytes), not a uavtrack result file")
        try:
            zf = zipfile.ZipFile(f)
        except (zipfile.BadZipFile, EOFError, ValueError, NotImplementedError) as exc:
            raise _Bad(f"not a uavtrack result file (not an NPZ/zip archive: {exc})") from exc
        with zf:
            infos = zf.infolist()
            if len(infos) > _MAX_MEMBERS:
                raise _Bad(f"{len(infos)} members, more than a result file has")
            members = {info.filename: info for info in infos}
            if len(members) != len(infos):
                raise _Bad("duplicate member names")
            if "meta.npy" not in members:
                raise _Bad("not a uavtrack result file (no 'meta' entry)")
            # the metadata: a 0-d unicode array of JSON text
            meta_info = members["meta.npy"]
            dtype, shape, _ = _npy_header(zf, meta_info)
            if dtype.kind != "U" or shape != ():
                raise _Bad(f"meta must be a 0-d unicode array of JSON text, got dtype {dtype}, shape {shape}")
            _check_member(zf, meta_info, dtype, (), MAX_META_BYTES)
            meta = _parse_meta(str(_read_member(zf, meta_info)))
            try:
                scenario = Scenario(**meta["scenario"])
            except (TypeError, ValueError) as exc:
                raise _Bad(f"the stored scenario is invalid: {exc}") from exc
            # every array's header, before reading any array
            missing = [name for name in fields if f"{name}.npy" not in members]
            if missing:
                raise _Bad(f"missing fields {', '.join(missing)}")
            if meta.get("samples") is not None:
                samples = meta["samples"]
            else:  # files written before the sample count was recorded
                _, t_shape, _ = _npy_header(zf, members["t.npy"])
                if len(t_shape) != 1:
                    raise _Bad(f"t has shape {t_shape}, expected (samples,)")
                samples = t_shape[0]
            features = len(scenario.target_points)
            budget = max_bytes
            for name in fields:
                dtype, shape = field_layout(name, samples, features)
                budget -= _check_member(zf, members[f"{name}.npy"], dtype, shape, budget)
            arrays = {name: _read_member(zf, members[f"{name}.npy"]) for name in fields}
    for a in arrays.values():
        a.setflags(write=False)
    return arrays, meta, scenario


def csv_header(result: Any) -> list[str]:
    """Column names "field_component [unit]" of :func:`to_csv`."""
    n = result.features_px.shape[1]
    names = []
    for field, (unit, components) in CSV_COLUMNS.items():
        prefixes = [f"{field}_{k}" for k in range(n)] if field.endswith("features_px") else [field]
        for prefix in prefixes:
            for c in components:
                names.append(f"{prefix}{'_' + c if c else ''} [{unit}]")
    return names


def to_csv(result: Any, path: str | Path) -> Path:
    """Write a flat time-series table: one row per sample, one column per component, with a
    header naming each column and its unit. NaN (features not visible) is written as ``nan``.
    Pixel columns (``*_px_*_u``, ``*_n``) are in the image convention of ``SimulationResult``:
    real features with the origin at the image's top-left corner, virtual ones and the
    centroid relative to the principal point. Written atomically (``uavtrack._io``)."""
    path = Path(path)
    T = len(result.t)
    columns = [np.asarray(getattr(result, field), dtype=float).reshape(T, -1) for field in CSV_COLUMNS]
    table = np.hstack(columns)
    header = csv_header(result)
    assert table.shape[1] == len(header)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


def to_dict(result: Any) -> dict[str, Any]:
    """Plain Python types (lists, floats, str), ready for ``json.dumps``. Non-finite numbers
    (NaN for invisible features) become None so that the JSON is strict."""

    def clean(x: Any) -> Any:
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, list):
            return [clean(v) for v in x]
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        return x

    out: dict[str, Any] = {name: getattr(result, name).tolist() for name in CSV_COLUMNS}
    out.update(
        events=result.events,
        desired_height=result.desired_height,
        status=result.status,
        message=result.message,
        scenario=result.scenario.to_dict(),
    )
    return clean(out)
