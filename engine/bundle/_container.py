"""The container behind every vsprite file: a zip archive of ``.npy`` arrays.

A vsprite file (``.sprites``, ``.vsb``, ``.vtx``) is a plain zip archive, and also a
valid NumPy ``.npz`` file. It holds one ``meta.json`` member (UTF-8 JSON object) and
one ``NAME.npy`` member per array, in NumPy's documented ``.npy`` format. Any
language with a zip reader can read it; see ``FORMAT.md`` beside this module.

Reading never executes code: ``.npy`` headers are parsed by NumPy's header reader,
object dtypes are refused, and every array's dtype, shape and index range is
checked against a schema before the caller sees it.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import BundleError
from ..io._atomic import atomic_output

FORMAT_NAME = "vsprite"
#: Highest container format version this code reads and the version it writes.
FORMAT_VERSION = 1
META_MEMBER = "meta.json"
_MAX_META_BYTES = 16 << 20
# Fixed zip timestamps make files byte-identical for identical inputs.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class ArraySpec:
    """What one array in a vsprite file must look like.

    Parameters
    ----------
    dtype : str
        NumPy dtype string, e.g. ``"<f4"``, ``"|u1"``, ``"<i4"``.
    shape : tuple
        Each entry is an int (fixed size) or a symbol such as ``"N"``; a symbol
        must have the same value wherever it appears in one file.
    required : bool
        Whether the array must be present.
    index_of : str, optional
        The values index a dimension: ``0 <= value < dims[index_of]``.
    finite : bool
        Floating values must be finite (no NaN or inf).
    nonnegative : bool
        Values must be ``>= 0``.
    doc : str
        One line for ``FORMAT.md`` and error messages.
    """

    dtype: str
    shape: tuple
    required: bool = True
    index_of: str | None = None
    finite: bool = False
    nonnegative: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Schema:
    """All arrays of one kind of file, plus whole-file checks."""

    kind: str
    arrays: Mapping[str, ArraySpec]
    required_meta: tuple = ()
    checks: tuple = field(default=())  # callables (meta, arrays, dims) -> error str or None


def _fail(path, message) -> BundleError:
    return BundleError(f"{path}: {message}")


def write_container(path, kind: str, meta: Mapping, arrays: Mapping[str, np.ndarray],
                    compress=(), schema: Schema | None = None) -> Path:
    """Write ``arrays`` and ``meta`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
        Output file.
    kind : str
        ``"sprites"``, ``"bundle"`` or ``"texture"``; stored in the metadata.
    meta : mapping
        JSON-serialisable metadata.
    arrays : mapping of str to ndarray
        Arrays to store; each is converted to the schema's dtype when a schema is
        given, and validated exactly as a reader would.
    compress : iterable of str or bool
        Names of arrays to deflate (``True`` for all). Stored arrays load faster;
        deflated ones make smaller files.
    """
    path = Path(path)
    arrays = dict(arrays)
    if schema is not None:
        for name, spec in schema.arrays.items():
            if name in arrays:
                arrays[name] = np.ascontiguousarray(arrays[name], dtype=np.dtype(spec.dtype))
        # Validate what we are about to write with the reader's own rules.
        validate(path, dict(meta, kind=kind), arrays, schema)
    full_meta = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "kind": kind}
    full_meta.update({k: v for k, v in meta.items() if k not in full_meta})
    meta_bytes = json.dumps(full_meta, sort_keys=True, indent=1, default=_json_default).encode()
    compress_all = compress is True
    compress = set() if compress in (False, None, True) else set(compress)
    with atomic_output(path) as tmp:
        with zipfile.ZipFile(tmp, "w", allowZip64=True) as zf:
            info = zipfile.ZipInfo(META_MEMBER, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, meta_bytes)
            for name in sorted(arrays):
                arr = np.ascontiguousarray(arrays[name])
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
                deflate = compress_all or name in compress
                info.compress_type = zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED
                with zf.open(info, "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, arr, allow_pickle=False)
    return path


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return os.fspath(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _open_zip(path) -> zipfile.ZipFile:
    path = Path(path)
    if not path.exists():
        raise _fail(path, "no such file")
    if path.is_dir():
        raise _fail(path, "is a folder, not a vsprite file")
    try:
        return zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise _fail(path, "not a vsprite file (not a zip archive, or truncated)") from None
    except OSError as exc:
        raise _fail(path, f"cannot read ({exc.strerror or exc})") from None


def _read_meta(path, zf: zipfile.ZipFile) -> dict:
    try:
        info = zf.getinfo(META_MEMBER)
    except KeyError:
        raise _fail(path, f"not a vsprite file (no {META_MEMBER})") from None
    if info.file_size > _MAX_META_BYTES:
        raise _fail(path, f"{META_MEMBER} is implausibly large")
    try:
        meta = json.loads(zf.read(info).decode("utf-8"))
    except (zipfile.BadZipFile, ValueError, UnicodeDecodeError, EOFError, OSError) as exc:
        raise _fail(path, f"corrupt {META_MEMBER} ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise _fail(path, "not a vsprite file (meta.json has no vsprite format tag)")
    version = meta.get("version")
    if not isinstance(version, int) or version < 1:
        raise _fail(path, f"invalid format version {version!r}")
    if version > FORMAT_VERSION:
        raise _fail(path, f"written by a newer vsprite (format version {version}; this "
                          f"vsprite reads up to version {FORMAT_VERSION}); upgrade vsprite")
    return meta


def read_meta(path) -> dict:
    """Return the metadata of a vsprite file without reading its arrays."""
    with _open_zip(path) as zf:
        return _read_meta(path, zf)


def _read_array(path, zf: zipfile.ZipFile, name: str, spec: ArraySpec | None) -> np.ndarray:
    member = f"{name}.npy"
    info = zf.getinfo(member)
    try:
        with zf.open(info) as f:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
            else:
                raise ValueError(f"unsupported .npy version {version}")
            if dtype.hasobject:
                raise _fail(path, f"array {name!r} has an object dtype, which is never loaded")
            if spec is not None and dtype != np.dtype(spec.dtype):
                raise _fail(path, f"array {name!r} has dtype {dtype.str}, expected {spec.dtype}")
            if spec is not None and len(shape) != len(spec.shape):
                raise _fail(path, f"array {name!r} has {len(shape)} dimensions, expected "
                                  f"{len(spec.shape)}")
            nbytes = math.prod(shape) * dtype.itemsize
            # Never allocate more than the archive can actually hold: a stored member
            # is no larger than its compressed size, deflate expands at most ~1032x.
            limit = info.compress_size * (1 if info.compress_type == zipfile.ZIP_STORED else 1100)
            if nbytes > min(info.file_size, limit + 4096):
                raise _fail(path, f"array {name!r} is truncated (header claims {nbytes} bytes, "
                                  f"member holds {info.file_size})")
            out = np.empty(shape, dtype=dtype, order="F" if fortran else "C")
            view = memoryview(out.reshape(-1, order="A").view(np.uint8)) if nbytes else None
            got = 0
            while view is not None and got < nbytes:
                n = f.readinto(view[got:])
                if not n:
                    break
                got += n
            if got != nbytes:
                raise _fail(path, f"array {name!r} is truncated")
            return np.ascontiguousarray(out)
    except BundleError:
        raise
    except (zipfile.BadZipFile, ValueError, EOFError, OSError, KeyError) as exc:
        raise _fail(path, f"array {name!r} is corrupt ({exc})") from None


def read_container(path, schema: Schema, names=None) -> tuple[dict, dict]:
    """Read and validate a vsprite file of ``schema.kind``.

    Parameters
    ----------
    path : path-like
        The file.
    schema : Schema
        What the file must hold.
    names : iterable of str, optional
        Read only these arrays (their specs are still checked); default all.

    Returns
    -------
    meta : dict
    arrays : dict of str to ndarray

    Raises
    ------
    BundleError
        With a one-line message naming the file and the problem.
    """
    path = Path(path)
    with _open_zip(path) as zf:
        meta = _read_meta(path, zf)
        kind = meta.get("kind")
        if kind != schema.kind:
            hint = {"sprites": "run `vsprite build` on it first"}.get(kind, "")
            raise _fail(path, f"is a {kind!r} file, expected a {schema.kind!r} file"
                              + (f"; {hint}" if hint and schema.kind == "bundle" else ""))
        members = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
        wanted = list(schema.arrays) if names is None else list(names)
        arrays = {}
        for name in wanted:
            spec = schema.arrays.get(name)
            if name not in members:
                if spec is not None and spec.required:
                    raise _fail(path, f"array {name!r} is missing ({spec.doc or 'required'})")
                continue
            arrays[name] = _read_array(path, zf, name, spec)
    validate(path, meta, arrays, schema, partial=names is not None)
    return meta, arrays


def validate(path, meta: Mapping, arrays: Mapping[str, np.ndarray], schema: Schema,
             partial: bool = False) -> dict:
    """Check arrays against ``schema``; return the bound dimension symbols.

    Raises :class:`BundleError` with a message naming ``path`` and the first problem.
    """
    for key in schema.required_meta:
        if key not in meta:
            raise _fail(path, f"metadata key {key!r} is missing")
    dims: dict[str, int] = {}
    for name, spec in schema.arrays.items():
        if name not in arrays:
            if spec.required and not partial:
                raise _fail(path, f"array {name!r} is missing")
            continue
        arr = arrays[name]
        if arr.dtype != np.dtype(spec.dtype):
            raise _fail(path, f"array {name!r} has dtype {arr.dtype.str}, expected {spec.dtype}")
        if arr.ndim != len(spec.shape):
            raise _fail(path, f"array {name!r} has shape {arr.shape}, expected "
                              f"{_shape_text(spec.shape)}")
        for axis, (want, got) in enumerate(zip(spec.shape, arr.shape)):
            if isinstance(want, int):
                ok = got == want
            else:
                ok = dims.setdefault(want, got) == got
            if not ok:
                bound = {k: v for k, v in dims.items() if k in spec.shape}
                raise _fail(path, f"array {name!r} has shape {arr.shape}, expected "
                                  f"{_shape_text(spec.shape)} with {bound}")
    for name, spec in schema.arrays.items():
        arr = arrays.get(name)
        if arr is None or arr.size == 0:
            continue
        if spec.finite and arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise _fail(path, f"array {name!r} holds NaN or infinite values")
        if spec.nonnegative and arr.min() < 0:
            raise _fail(path, f"array {name!r} holds negative values")
        if spec.index_of is not None:
            limit = dims.get(spec.index_of)
            if limit is None:
                continue  # the indexed array was not read (partial read)
            lo, hi = int(arr.min()), int(arr.max())
            if lo < 0 or hi >= limit:
                raise _fail(path, f"array {name!r} holds index {hi if hi >= limit else lo}, "
                                  f"outside 0..{limit - 1}")
    for check in schema.checks:
        problem = check(meta, arrays, dims)
        if problem:
            raise _fail(path, problem)
    return dims


def _shape_text(shape) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
