"""The output directory of a campaign: a manifest and one record file per finished batch.

Layout::

    DIR/manifest.json           the CampaignSpec, its fingerprint, the record format
    DIR/parts/part-<first>-<last>-<token>.parquet   (or .jsonl without pyarrow)

Part files are written to a temporary name and renamed into place (``os.replace``, atomic on
POSIX), so a part is either complete or absent; the directory listing, not the manifest, says
which runs are finished. Columnar format: Apache Parquet via pyarrow (the ``campaigns`` extra):
typed columns, compressed, readable by pandas/polars/DuckDB/Spark. Without pyarrow the parts
are JSON Lines (one record per line, floats written with ``repr`` so they round-trip bit for
bit; NaN/inf as the non-standard JSON tokens Python reads back); both kinds can be mixed in one
directory and are read back by :func:`load_records`.
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .spec import CampaignSpec

__all__ = ["HAVE_PYARROW", "CampaignDirError", "finished_runs", "load_record_list", "load_records",
           "open_campaign", "read_manifest", "to_columns", "write_part"]

try:
    import pyarrow as _pa
    import pyarrow.parquet as _pq

    HAVE_PYARROW = True
except ImportError:  # pragma: no cover - exercised only without the extra
    HAVE_PYARROW = False

MANIFEST = "manifest.json"
PARTS = "parts"


class CampaignDirError(ValueError):
    """An output directory that holds a different campaign or an unreadable manifest."""


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def open_campaign(out: str | Path, spec: CampaignSpec) -> Path:
    """Create ``out`` for ``spec`` or check that it already holds ``spec``'s campaign.

    Raises
    ------
    CampaignDirError
        ``out`` holds a manifest of another campaign (different fingerprint).
    """
    out = Path(out)
    (out / PARTS).mkdir(parents=True, exist_ok=True)
    path = out / MANIFEST
    fp = spec.fingerprint()
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CampaignDirError(f"Cannot read {str(path)!r}: {exc}") from exc
        if old.get("fingerprint") != fp:
            raise CampaignDirError(
                f"Output directory {str(out)!r} holds a different campaign (fingerprint "
                f"{str(old.get('fingerprint'))[:12]} != {fp[:12]}): use another --out or the "
                "same scenario, settings and seed")
    manifest = {"format": 1, "fingerprint": fp, "n_runs": spec.n_runs,
                "record_format": "parquet" if HAVE_PYARROW else "jsonl",
                "spec": spec.to_dict()}
    _atomic_write(path, json.dumps(manifest, indent=1, allow_nan=True).encode())
    return out


def read_manifest(out: str | Path) -> dict[str, Any]:
    """The manifest of campaign directory ``out``."""
    path = Path(out) / MANIFEST
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, json.JSONDecodeError) as exc:
        raise CampaignDirError(f"Cannot read campaign manifest {str(path)!r}: {exc}") from exc


def write_part(out: str | Path, records: Sequence[Mapping[str, Any]]) -> Path:
    """Write one batch of records as one part file; returns its path."""
    runs = [int(r["run"]) for r in records]
    name = f"part-{min(runs):09d}-{max(runs):09d}-{secrets.token_hex(4)}"
    parts = Path(out) / PARTS
    if HAVE_PYARROW:
        import io

        buf = io.BytesIO()
        _pq.write_table(_pa.Table.from_pylist([dict(r) for r in records]), buf)
        path = parts / f"{name}.parquet"
        _atomic_write(path, buf.getvalue())
    else:
        path = parts / f"{name}.jsonl"
        lines = "".join(json.dumps(dict(r), allow_nan=True) + "\n" for r in records)
        _atomic_write(path, lines.encode())
    return path


def _read_part(path: Path) -> list[dict[str, Any]]:
    if path.suffix == ".parquet":
        if not HAVE_PYARROW:
            raise CampaignDirError(f"{str(path)!r} is Parquet: pip install 'lagmpc[campaigns]'")
        return list(_pq.read_table(path).to_pylist())
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _part_files(out: str | Path) -> list[Path]:
    parts = Path(out) / PARTS
    if not parts.is_dir():
        return []
    return sorted(p for p in parts.iterdir()
                  if p.suffix in (".parquet", ".jsonl") and not p.name.startswith("."))


def load_record_list(out: str | Path) -> list[dict[str, Any]]:
    """Every record of ``out``, sorted by run index.

    Raises
    ------
    CampaignDirError
        A run appears in two part files (never written by this package; a sign of copied
        or hand-edited parts).
    """
    seen: dict[int, dict[str, Any]] = {}
    for p in _part_files(out):
        for rec in _read_part(p):
            run = int(rec["run"])
            if run in seen:
                raise CampaignDirError(f"Run {run} appears twice in {str(out)!r} (in {p.name})")
            seen[run] = rec
    return [seen[k] for k in sorted(seen)]


def finished_runs(out: str | Path) -> set[int]:
    """Run indices already recorded in ``out``."""
    return {int(r["run"]) for r in load_record_list(out)}


def load_records(out: str | Path) -> dict[str, np.ndarray]:
    """Records of ``out`` as columns (numpy arrays, sorted by run); absent values are NaN
    (numbers) or None (objects)."""
    return to_columns(load_record_list(out))


def to_columns(records: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Records (dicts) -> ``{column: array}`` with the union of the keys."""
    keys = list(dict.fromkeys(k for r in records for k in r))
    cols: dict[str, np.ndarray] = {}
    for k in keys:
        vals = [r.get(k) for r in records]
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, bool) for v in present) and len(present) == len(vals):
            cols[k] = np.array(vals, dtype=bool)
        elif present and all(isinstance(v, int | float) and not isinstance(v, bool)
                             for v in present):
            if all(isinstance(v, int) for v in present) and len(present) == len(vals):
                cols[k] = np.array(vals, dtype=np.int64)
            else:
                cols[k] = np.array([np.nan if v is None else v for v in vals], dtype=float)
        else:
            cols[k] = np.array(vals, dtype=object)
    return cols
