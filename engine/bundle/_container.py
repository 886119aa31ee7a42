"""The container behind every vsprite file: a zip archive of ``.npy`` arrays.

A vsprite file (``.sprites``, ``.vsb``, ``.vtx``) is a plain zip archive, and also a
valid NumPy ``.npz`` file. It holds one ``meta.json`` member (UTF-8 JSON object) and
one ``NAME.npy`` member per array, in NumPy's documented ``.npy`` format. Any
language with a zip reader can read it; see ``FORMAT.md`` beside this module.

Reading never executes code: ``.npy`` headers are parsed by NumPy's header reader,
object dtypes are refused, and every array's dtype, shape and index range is
checked against a schema before the caller sees it. Reading never trusts the
archive either: only stored and deflated members without exotic flags are
opened, a member's declared size must match its ``.npy`` header and be
plausible for its compressed size (no zip bombs), ``meta.json`` is checked
against the schema's declared fields before any value is used, and every
failure of the parsers below is one :class:`BundleError` line. Only a regular file
is read at all (not a FIFO, a device or a socket), and never past its size.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import BundleError
from ..io import atomic_output, open_input
from .meta import MAX_META_DEPTH, _shown, check_meta, nesting_depth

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
    bound : float, optional
        Values must lie in ``[-bound, bound]``: finite but absurd values (a flipped
        exponent bit) would overflow to infinity in the runtime's arithmetic.
    doc : str
        One line for ``FORMAT.md`` and error messages.
    """

    dtype: str
    shape: tuple
    required: bool = True
    index_of: str | None = None
    finite: bool = False
    nonnegative: bool = False
    bound: float | None = None
    doc: str = ""


@dataclass(frozen=True)
class Schema:
    """All arrays of one kind of file, plus whole-file checks."""

    kind: str
    arrays: Mapping[str, ArraySpec]
    required_meta: tuple = ()
    checks: tuple = field(default=())  # callables (meta, arrays, dims) -> error str or None
    meta: Mapping = field(default_factory=dict)  # key -> _meta.Field, checked before use
    # symbol -> (low, high): checked from the .npy headers, before any data is
    # inflated; zero sprites or directions would divide by zero at run time.
    dims: Mapping = field(default_factory=dict)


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


# Every way a damaged or hostile archive can make zipfile, zlib, struct or NumPy's
# header parser fail. They are caught only around the parsing of file bytes, and
# each becomes one BundleError line naming the file and the member.
_PARSE_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, struct.error,
                 NotImplementedError, RuntimeError, ValueError, TypeError, EOFError,
                 OSError, KeyError, OverflowError, UnicodeDecodeError, SyntaxError,
                 tokenize.TokenError)  # NumPy tokenizes .npy headers

#: Compression methods a reader accepts: the two the writer uses.
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}
#: General-purpose flag bits the writer can set: 0x08 (sizes in a data descriptor,
#: when writing to a stream) and 0x800 (UTF-8 names). Anything else (encryption,
#: patched data, ...) is refused before zipfile sees it.
_ALLOWED_FLAGS = 0x0008 | 0x0800
#: Deflate's best case is about 1032:1; a member that claims more is a zip bomb or
#: corrupt, and is refused before a byte is inflated. The constant covers the
#: few bytes of framing in tiny members.
_DEFLATE_MAX_RATIO = 1032
_DEFLATE_SLACK = 1024
#: The local file header (PKZIP APPNOTE 4.3.7): signature, versions, flags, method, ...
_LOCAL_HEADER = struct.Struct("<4s2B4HL2L2H")
_LOCAL_SIGNATURE = b"PK\003\004"
#: Bytes read to parse a ``.npy`` header. vsprite's headers are ~128 bytes and
#: NumPy refuses more than 10,000 by default; reading a bounded prefix means a
#: header that claims 4 GiB is never inflated.
_NPY_PREFIX = 16 << 10
_NPY_MAGIC = b"\x93NUMPY"


#: What a reader of each kind of file asks for, when the path is not a regular file.
_EXPECTED = {"bundle": "a .vsb bundle file", "sprites": "a .sprites file",
             "texture": "a .vtx video texture file"}
_ANY_KIND = "a vsprite file (.vsb, .sprites or .vtx)"


@contextlib.contextmanager
def _open_zip(path, expected: str = _ANY_KIND):
    """The archive at ``path``, its members checked; closed (file too) on leaving.

    Only a regular file is opened (a FIFO, a device such as ``/dev/zero``, a socket
    or a folder is refused in one line before it is opened), and no read goes past
    the size the file had when it was opened (:func:`vsprite.io.open_input`).
    """
    path = Path(path)
    fp = open_input(path, expected, error=BundleError)
    try:
        try:
            zf = zipfile.ZipFile(fp)
        except _PARSE_ERRORS:  # includes OSError: a seek to a bogus offset
            raise _fail(path, "not a vsprite file (not a zip archive, or truncated)") from None
        with zf:
            size = fp.raw.size
            for info in zf.infolist():
                _check_member(path, zf, info, size)
            yield zf
    finally:
        fp.close()


def _check_member(path, zf: zipfile.ZipFile, info: zipfile.ZipInfo, archive_size: int):
    """Refuse a member zipfile cannot read safely, before anything is inflated.

    Checks the central directory entry and the member's own local header: the
    compression method, the flag bits, that the data lies inside the archive,
    and that the declared size is plausible for the compressed size.
    """
    name = info.filename
    for where, method, flags in (("", info.compress_type, info.flag_bits),
                                 ("local header of ", *_local_method_flags(path, zf, info))):
        if method not in _METHODS:
            raise _fail(path, f"{where}member {name!r} uses zip compression method {method}; "
                              f"only stored and deflated members are read")
        if flags & ~_ALLOWED_FLAGS:
            what = "encrypted" if flags & 0x41 else f"flag bits {flags & ~_ALLOWED_FLAGS:#06x}"
            raise _fail(path, f"{where}member {name!r} is {what}, which vsprite never writes")
    if info.compress_size > archive_size or info.header_offset + info.compress_size > archive_size:
        raise _fail(path, f"member {name!r} is truncated (it claims more bytes than the file has)")
    if info.compress_type == zipfile.ZIP_STORED and info.file_size != info.compress_size:
        raise _fail(path, f"member {name!r} is stored but declares {info.file_size} bytes in "
                          f"{info.compress_size}")
    if (info.compress_type == zipfile.ZIP_DEFLATED
            and info.file_size > info.compress_size * _DEFLATE_MAX_RATIO + _DEFLATE_SLACK):
        raise _fail(path, f"member {name!r} claims to inflate {info.compress_size} bytes to "
                          f"{info.file_size}, more than deflate can (a zip bomb or corrupt)")


def _local_method_flags(path, zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[int, int]:
    """Compression method and flag bits from the member's local file header.

    zipfile trusts the central directory for most things but reads flags from
    here too; a flipped byte in either must be caught.
    """
    try:
        zf.fp.seek(info.header_offset)
        raw = zf.fp.read(_LOCAL_HEADER.size)
    except (OSError, ValueError, OverflowError):
        raw = b""
    if len(raw) != _LOCAL_HEADER.size or raw[:4] != _LOCAL_SIGNATURE:
        raise _fail(path, f"member {info.filename!r} has a corrupt local header")
    fields = _LOCAL_HEADER.unpack(raw)
    return fields[4], fields[3]


def _read_meta(path, zf: zipfile.ZipFile) -> dict:
    try:
        info = zf.getinfo(META_MEMBER)
    except KeyError:
        raise _fail(path, f"not a vsprite file (no {META_MEMBER})") from None
    if info.file_size > _MAX_META_BYTES:
        raise _fail(path, f"{META_MEMBER} is implausibly large")
    try:
        with zf.open(info) as f:
            raw = f.read(_MAX_META_BYTES + 1)
        meta = json.loads(raw.decode("utf-8"))
    except _PARSE_ERRORS as exc:  # RecursionError (deep nesting) is a RuntimeError
        raise _fail(path, f"corrupt {META_MEMBER} ({_reason(exc)})") from None
    if not isinstance(meta, dict):
        raise _fail(path, f"not a vsprite file ({META_MEMBER} is a JSON "
                          f"{type(meta).__name__}, not an object)")
    if meta.get("format") != FORMAT_NAME:
        raise _fail(path, "not a vsprite file (meta.json has no vsprite format tag)")
    if nesting_depth(meta) > MAX_META_DEPTH:
        raise _fail(path, f"{META_MEMBER} is nested more than {MAX_META_DEPTH} levels deep")
    version = meta.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _fail(path, f"invalid format version {_shown(version)}")
    if version > FORMAT_VERSION:
        raise _fail(path, f"written by a newer vsprite (format version {_shown(version)}; "
                          f"this vsprite reads up to version {FORMAT_VERSION}); upgrade vsprite")
    if not isinstance(meta.get("kind"), str):
        raise _fail(path, f"metadata kind = {_shown(meta.get('kind'))} is not a file kind")
    return meta


def _reason(exc: BaseException) -> str:
    """An exception as a short phrase for a one-line message."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 80 else text[:77] + "..."


def read_meta(path) -> dict:
    """Return the metadata of a vsprite file without reading its arrays."""
    with _open_zip(path) as zf:
        return _read_meta(path, zf)


@dataclass(frozen=True)
class _NpyHeader:
    """What a member's ``.npy`` header declares, read before any data is inflated."""

    dtype: np.dtype
    shape: tuple
    fortran: bool
    data_offset: int  # bytes of magic + header before the data

    @property
    def nbytes(self) -> int:
        return math.prod(self.shape) * self.dtype.itemsize


def _read_npy_header(path, zf: zipfile.ZipFile, name: str) -> _NpyHeader:
    """Parse the ``.npy`` header of member ``NAME.npy`` from a bounded prefix.

    The member's declared size must be exactly header + ``prod(shape) * itemsize``.
    """
    info = zf.getinfo(f"{name}.npy")
    try:
        with zf.open(info) as f:
            prefix = f.read(min(info.file_size, _NPY_PREFIX))
        if prefix[:6] != _NPY_MAGIC or len(prefix) < 10:
            raise ValueError("not a .npy array (bad magic)")
        version = (prefix[6], prefix[7])
        length_bytes = {(1, 0): 2, (2, 0): 4}.get(version)
        if length_bytes is None:
            raise ValueError(f"unsupported .npy version {version[0]}.{version[1]}")
        header_len = int.from_bytes(prefix[8:8 + length_bytes], "little")
        data_offset = 8 + length_bytes + header_len
        if data_offset > len(prefix):
            raise ValueError(f".npy header of {header_len} bytes is implausibly long")
        stream = io.BytesIO(prefix[:data_offset])
        np.lib.format.read_magic(stream)
        read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read(stream, max_header_size=_NPY_PREFIX)
    except _PARSE_ERRORS as exc:
        raise _fail(path, f"array {name!r} is corrupt ({_reason(exc)})") from None
    if dtype.hasobject:
        raise _fail(path, f"array {name!r} has an object dtype, which is never loaded")
    if any(s < 0 for s in shape):
        raise _fail(path, f"array {name!r} has a negative dimension in shape {shape}")
    header = _NpyHeader(dtype, tuple(int(s) for s in shape), bool(fortran), data_offset)
    if info.file_size != data_offset + header.nbytes:
        raise _fail(path, f"array {name!r} declares {info.file_size} bytes, but its .npy "
                          f"header's shape {header.shape} needs {data_offset + header.nbytes}")
    return header


def _read_array(path, zf: zipfile.ZipFile, name: str, header: _NpyHeader) -> np.ndarray:
    """Inflate exactly the declared bytes of a member whose header has been checked."""
    info = zf.getinfo(f"{name}.npy")
    out = np.empty(header.shape, dtype=header.dtype, order="F" if header.fortran else "C")
    nbytes = header.nbytes
    try:
        with zf.open(info) as f:
            if len(f.read(header.data_offset)) != header.data_offset:
                raise EOFError("truncated")
            view = memoryview(out.reshape(-1, order="A").view(np.uint8)) if nbytes else None
            got = 0
            while view is not None and got < nbytes:
                n = f.readinto(view[got:])
                if not n:
                    break
                got += n
            # Reading to the declared end lets zipfile check the CRC-32.
            if got == nbytes:
                f.read(1)
    except _PARSE_ERRORS as exc:
        raise _fail(path, f"array {name!r} is corrupt ({_reason(exc)})") from None
    if got != nbytes:
        raise _fail(path, f"array {name!r} is truncated")
    return np.ascontiguousarray(out)


def read_container(path, schema: Schema, names=None) -> tuple[dict, dict]:
    """Read and validate a vsprite file of ``schema.kind``.

    Nothing is inflated before it has been checked: the members' compression,
    flags and sizes (:func:`_check_member`), the metadata against the schema's
    declared fields, and every ``.npy`` header's dtype and shape against the
    schema's and against each other. Only then are exactly the declared bytes
    read, and the values checked.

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
    with _open_zip(path, _EXPECTED.get(schema.kind, _ANY_KIND)) as zf:
        meta = _read_meta(path, zf)
        kind = meta.get("kind")
        if kind != schema.kind:
            hint = {"sprites": "run `vsprite build` on it first"}.get(kind, "")
            raise _fail(path, f"is a {kind!r} file, expected a {schema.kind!r} file"
                              + (f"; {hint}" if hint and schema.kind == "bundle" else ""))
        _check_metadata(path, meta, schema)
        members = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
        wanted = list(schema.arrays) if names is None else list(names)
        headers = {}
        for name in wanted:
            spec = schema.arrays.get(name)
            if name not in members:
                if spec is not None and spec.required:
                    raise _fail(path, f"array {name!r} is missing ({spec.doc or 'required'})")
                continue
            headers[name] = _read_npy_header(path, zf, name)
        # Shapes agree before a byte of data is inflated, so a member whose header
        # claims a huge (but honestly compressed) array is refused cheaply.
        _bind_shapes(path, {n: (h.dtype, h.shape) for n, h in headers.items()}, schema)
        arrays = {name: _read_array(path, zf, name, header) for name, header in headers.items()}
    validate(path, meta, arrays, schema, partial=names is not None)
    return meta, arrays


def _check_metadata(path, meta: Mapping, schema: Schema) -> None:
    for key in schema.required_meta:
        if key not in meta:
            raise _fail(path, f"metadata key {key!r} is missing")
    problem = check_meta(meta, schema.meta)
    if problem:
        raise _fail(path, problem)


def _bind_shapes(path, shapes: Mapping[str, tuple], schema: Schema) -> dict[str, int]:
    """Check each array's ``(dtype, shape)`` against its spec; return the bound symbols."""
    dims: dict[str, int] = {}
    for name, spec in schema.arrays.items():
        if name not in shapes:
            continue
        dtype, shape = shapes[name]
        if dtype != np.dtype(spec.dtype):
            raise _fail(path, f"array {name!r} has dtype {dtype.str}, expected {spec.dtype}")
        if len(shape) != len(spec.shape):
            raise _fail(path, f"array {name!r} has shape {tuple(shape)}, expected "
                              f"{_shape_text(spec.shape)}")
        for want, got in zip(spec.shape, shape):
            ok = got == want if isinstance(want, int) else dims.setdefault(want, got) == got
            if not ok:
                bound = {k: v for k, v in dims.items() if k in spec.shape}
                raise _fail(path, f"array {name!r} has shape {tuple(shape)}, expected "
                                  f"{_shape_text(spec.shape)} with {bound}")
    for symbol, (low, high) in schema.dims.items():
        value = dims.get(symbol)
        if value is not None and not low <= value <= high:
            raise _fail(path, f"dimension {symbol} = {value} is outside {low}..{high}")
    return dims


def validate(path, meta: Mapping, arrays: Mapping[str, np.ndarray], schema: Schema,
             partial: bool = False) -> dict:
    """Check metadata and arrays against ``schema``; return the bound dimension symbols.

    Raises :class:`BundleError` with a message naming ``path`` and the first problem.
    """
    _check_metadata(path, meta, schema)
    for name, spec in schema.arrays.items():
        if name not in arrays and spec.required and not partial:
            raise _fail(path, f"array {name!r} is missing")
    dims = _bind_shapes(path, {n: (a.dtype, a.shape) for n, a in arrays.items()
                               if n in schema.arrays}, schema)
    for name, spec in schema.arrays.items():
        arr = arrays.get(name)
        if arr is None or arr.size == 0:
            continue
        if spec.finite and arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise _fail(path, f"array {name!r} holds NaN or infinite values")
        if spec.nonnegative and arr.min() < 0:
            raise _fail(path, f"array {name!r} holds negative values")
        if spec.bound is not None and np.abs(arr).max() > spec.bound:
            raise _fail(path, f"array {name!r} holds values beyond +-{spec.bound:g} "
                              f"({spec.doc or 'implausible'})")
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
