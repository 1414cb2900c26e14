"""Model files: a ``.npz`` holding a JSON ``meta`` record and arrays, whose bytes depend only on
its contents (fixed zip timestamps), so a model's id (a hash of its file) is reproducible."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from psl_repro.atomic import replacing


def save_npz(path: str | Path, meta: dict, arrays: dict[str, np.ndarray]) -> Path:
    path = Path(path)
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)
    with replacing(path) as tmp:  # whole or not at all; a full disk leaves no temporary behind
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, arr in {"meta": blob, **arrays}.items():
                buf = io.BytesIO()
                np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, buf.getvalue())
    return path


def load_npz(path: str | Path, kind: str, file_format: str | tuple[str, ...]) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a file written by :func:`save_npz` in ``file_format`` (or one of several);
    ValueError otherwise."""
    formats = (file_format,) if isinstance(file_format, str) else tuple(file_format)
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a {kind} file ({exc})") from None
    try:
        meta = json.loads(bytes(data.pop("meta")).decode())
    except (KeyError, ValueError):
        raise ValueError(f"{path}: not a {kind} file (no metadata)") from None
    if meta.get("format") not in formats:
        raise ValueError(f"{path}: unsupported {kind.split()[0]} file format {meta.get('format')!r} "
                         f"(readable: {', '.join(formats)})")
    return meta, data
