"""What a campaign's output directory holds, and the check of it on resume.

``DIR/manifest.json`` records the campaign (its description and the SHA-256 of it), the
uavtrack version and the identity of the compiled core, and one entry per finished chunk:
its file, run range, row count, size and SHA-256. It is rewritten atomically after each chunk
(the chunk file first, then the manifest), so a crash at any point leaves the manifest
describing chunks that are complete on disk. On resume :meth:`Store.open` refuses a directory
that holds another campaign and checks every chunk against its entry; a chunk that is missing,
truncated, changed, a copy of another or not in the manifest is run again, with one line
saying why.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import json
import platform
from collections.abc import Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from uavtrack._core import __version__ as core_version
from uavtrack._io import OutputPathError, atomic_open, atomic_path
from uavtrack.campaign.config import Campaign
from uavtrack.campaign.distributions import CampaignError

if TYPE_CHECKING:
    import pandas as pd

MANIFEST = "manifest.json"
"""The manifest in the output directory."""

FORMAT = "uavtrack-campaign-manifest/1"
"""The ``format`` key of a manifest this version writes."""

_TEMPORARIES = (
    "chunks/.chunk-*.parquet.*.tmp.parquet",
    f".{MANIFEST}.*.tmp.json",
    ".results.*.tmp.*",
    ".report.md.*.tmp.md",
    ".*.png.*.tmp.png",
    ".campaign.lock.stale.*",
)
"""Leftovers of writes a killed process did not finish (the names of ``uavtrack._io``)."""


def chunk_path(directory: str | Path, index: int) -> Path:
    """Where chunk ``index`` is stored: ``DIR/chunks/chunk-00012.parquet``."""
    return Path(directory) / "chunks" / f"chunk-{index:05d}.parquet"


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def build_identity() -> dict[str, str]:
    """The uavtrack version, the compiled core's version and the SHA-256 of its file, and the
    Python and platform that ran it."""
    try:
        version = metadata.version("uavtrack")
    except metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree
        version = "unknown"
    spec = importlib.util.find_spec("uavtrack._core")
    core = Path(spec.origin if spec is not None and spec.origin else __file__)
    return {
        "uavtrack": version,
        "core": str(core_version),
        "core_file": core.name,
        "core_sha256": _sha256(core),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def _short_build() -> str:
    b = build_identity()
    return f"uavtrack {b['uavtrack']}, core {b['core']} {b['core_sha256'][:12]}"


def _differences(stored: Any, wanted: dict[str, Any]) -> str:
    if not isinstance(stored, dict):
        return "everything"
    keys = sorted(k for k in set(stored) | set(wanted) if stored.get(k) != wanted.get(k))
    return ", ".join(keys) or "its hash"


class Store:
    """The output directory of one campaign, held under its lock: chunks and manifest."""

    def __init__(self, directory: Path, campaign: Campaign, manifest: dict[str, Any]) -> None:
        self.directory = directory
        self.campaign = campaign
        self.manifest = manifest
        self.entries: dict[int, dict[str, Any]] = {e["index"]: e for e in manifest["chunks"]}
        self._lines: dict[int, str] = {}  # each entry serialised once: a save costs O(chunks) joins

    # --- opening -----------------------------------------------------------------------

    @classmethod
    def open(cls, directory: Path, campaign: Campaign, resume: bool, log: Callable[[str], None]) -> Store:
        """The store of ``directory``: new, or (``resume``) the one there, checked against
        ``campaign`` with its failed chunk entries removed (see the module docstring)."""
        path = directory / MANIFEST
        existing = sorted((directory / "chunks").glob("chunk-*.parquet"))
        if not path.exists():
            if existing or (directory / "campaign.json").exists():
                raise CampaignError(
                    f"{directory} holds chunk files but no {MANIFEST}: cannot tell what they belong to; "
                    "choose another directory"
                )
            store = cls(directory, campaign, cls._new_manifest(campaign))
            store.save()
            return store
        if not resume:
            raise CampaignError(
                f"{directory} already holds a campaign; resume it (--resume, resume=True) or choose another directory"
            )
        store = cls(directory, campaign, cls._load(path, campaign))
        store._remove_temporaries(log)
        store._verify(log)
        return store

    @staticmethod
    def _new_manifest(campaign: Campaign) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "config_sha256": campaign.config_hash(),
            "campaign": campaign.to_dict(),
            "build": build_identity(),
            "chunk_count": len(campaign.chunks),
            "chunks": [],
        }

    @staticmethod
    def _load(path: Path, campaign: Campaign) -> dict[str, Any]:
        try:
            manifest = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise CampaignError(f"{path}: unreadable manifest ({exc}); choose another directory") from None
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise CampaignError(f"{path}: not a {FORMAT} manifest; choose another directory")
        if manifest.get("config_sha256") != campaign.config_hash():
            raise CampaignError(
                f"{path.parent} holds a different campaign (differs in: "
                f"{_differences(manifest.get('campaign'), campaign.to_dict())}); "
                "resume with the same description or choose another directory"
            )
        chunks = manifest.get("chunks")
        if not isinstance(chunks, list) or not all(
            isinstance(e, dict) and isinstance(e.get("index"), int) for e in chunks
        ):
            raise CampaignError(f"{path}: the chunk list is malformed; choose another directory")
        return manifest

    def _remove_temporaries(self, log: Callable[[str], None]) -> None:
        """Delete what writes killed before their rename left (we hold the lock: no writer runs)."""
        left = [p for pattern in _TEMPORARIES for p in self.directory.glob(pattern)]
        for p in left:
            with contextlib.suppress(OSError):
                p.unlink()
        if left:
            log(f"{self.directory}: removed {len(left)} temporary file(s) left by an interrupted write")

    # --- verification ------------------------------------------------------------------

    @property
    def done(self) -> set[int]:
        """Indices of the chunks recorded (and, after :meth:`open`, verified)."""
        return set(self.entries)

    def _verify(self, log: Callable[[str], None]) -> None:
        checksums: dict[str, int] = {e.get("sha256"): i for i, e in self.entries.items()}
        failed = 0
        builds = set()
        for index, runs in enumerate(self.campaign.chunks):
            path = chunk_path(self.directory, index)
            entry = self.entries.get(index)
            if entry is None and not path.exists():
                continue  # not run yet
            problem = self._problem(path, entry, runs, checksums)
            if problem is None:
                builds.add(str(entry.get("build")) if entry else "")
                continue
            failed += 1
            self._forget(index)
            log(f"{path.name}: {problem}: running it again")
        for index in [i for i in self.entries if i >= len(self.campaign.chunks)]:
            self._forget(index)
        if failed:
            self.save()
        other = sorted(b for b in builds if b != _short_build())
        if other:
            log(f"note: chunks kept were computed by {'; '.join(other)}; this run uses {_short_build()}")

    def _problem(
        self, path: Path, entry: dict[str, Any] | None, runs: range, checksums: dict[str, int]
    ) -> str | None:
        """Why chunk ``path`` cannot be kept, or None."""
        expected_rows = len(runs) * len(self.campaign.controllers)
        if entry is None:
            return "not in the manifest (the previous run stopped before recording it)"
        if entry.get("runs") != [runs.start, runs.stop] or entry.get("rows") != expected_rows:
            return "its manifest entry does not match the campaign's chunks"
        if not path.is_file():
            return "missing"
        size = path.stat().st_size
        sha = _sha256(path)
        if sha == entry.get("sha256") and size == entry.get("bytes"):
            return None
        if sha in checksums and checksums[sha] != entry["index"]:
            return f"a copy of {chunk_path(self.directory, checksums[sha]).name}"
        return self._diagnose(path, size, entry, runs, expected_rows)

    def _diagnose(self, path: Path, size: int, entry: dict[str, Any], runs: range, expected_rows: int) -> str:
        """What is wrong with a chunk whose checksum does not match its entry."""
        import pandas as pd

        try:
            table = pd.read_parquet(path, columns=["run", "controller"])
        except Exception as exc:  # any reader error: the file is damaged
            if size < entry.get("bytes", 0):
                return f"truncated ({size} of {entry['bytes']} bytes)"
            return f"unreadable as Parquet ({type(exc).__name__})"
        pairs = list(table.itertuples(index=False, name=None))
        if len(pairs) != len(set(pairs)):
            return f"duplicated (run, controller) pairs ({len(pairs) - len(set(pairs))} repeated)"
        if len(pairs) != expected_rows:
            return f"{len(pairs)} rows instead of {expected_rows}"
        if {int(r) for r, _ in pairs} != set(runs):
            return f"holds runs other than {runs.start}-{runs.stop - 1} (a copy of another chunk?)"
        return "checksum mismatch (the file changed after it was written)"

    # --- writing -----------------------------------------------------------------------

    def _forget(self, index: int) -> None:
        self.entries.pop(index, None)
        self._lines.pop(index, None)

    def save(self) -> None:
        """Write the manifest atomically."""
        header = [f" {json.dumps(k)}: {json.dumps(v)}" for k, v in self.manifest.items() if k != "chunks"]
        for i in self.entries:
            if i not in self._lines:
                self._lines[i] = "  " + json.dumps(self.entries[i])
        chunks = ",\n".join(self._lines[i] for i in sorted(self.entries))
        text = "{\n" + ",\n".join([*header, f' "chunks": [\n{chunks}\n ]']) + "\n}\n"
        path = self.directory / MANIFEST
        try:
            with atomic_open(path) as f:
                f.write(text)
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot write the manifest: {exc.strerror or exc}") from None

    def write_chunk(self, index: int, table: pd.DataFrame) -> None:
        """Write chunk ``index`` (atomically) and then its manifest entry."""
        path = chunk_path(self.directory, index)
        runs = self.campaign.chunks[index]
        sha, size = self._write_file(path, table)
        self._forget(index)
        self.entries[index] = {
            "index": index,
            "file": f"chunks/{path.name}",
            "runs": [runs.start, runs.stop],
            "rows": len(table),
            "bytes": size,
            "sha256": sha,
            "build": _short_build(),
            "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        self.save()

    @staticmethod
    def _write_file(path: Path, table: pd.DataFrame) -> tuple[str, int]:
        """Write ``table`` to ``path`` atomically; its SHA-256 and size."""
        try:
            with atomic_path(path) as tmp:
                table.to_parquet(tmp, index=False)
                return _sha256(tmp), tmp.stat().st_size
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot write the chunk: {exc.strerror or exc}") from None

    def read_chunks(self, indices: Sequence[int]) -> list[pd.DataFrame]:
        """The tables of chunks ``indices``; a chunk that cannot be read loses its manifest
        entry (the next resume runs it again) and raises :class:`CampaignError`."""
        import pandas as pd

        tables = []
        for index in indices:
            path = chunk_path(self.directory, index)
            try:
                tables.append(pd.read_parquet(path))
            except Exception as exc:  # any reader error: the file is damaged
                self._forget(index)
                self.save()
                raise CampaignError(
                    f"{path}: unreadable ({type(exc).__name__}); its entry is removed: run with --resume again"
                ) from None
        return tables
