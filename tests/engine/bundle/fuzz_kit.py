"""Mutation fuzzing of vsprite files: seed files, mutations, and a pool of loader workers.

Used by ``test_fuzz_files.py`` (a few hundred mutants per kind, in CI) and by
``bench/fuzz_files.py`` (thousands). Every mutant is written to a real file and
handed to a worker subprocess (``fuzz_worker.py``), which loads it with the
project's own loader and then uses it as a program would: a bundle is stepped
(a World of 50 sprites) and rendered (headless EGL), a ``.sprites`` file is built
into a bundle that is loaded and stepped in turn, a ``.vtx`` is played in every
mode it offers and drawn on a quad; and ``vsprite inspect``'s code runs on each.
The worker reports one outcome per mutant; a worker that dies (a segfault) or
stops answering (a hang) is reported as such and replaced.

Outcomes: ``loaded`` and ``refused`` (a one-line :class:`vsprite.VspriteError`
naming the file) are the good ones. ``unexpected`` (any other exception),
``inspect_traceback``, ``nan``, ``bad_message``, ``crash`` and ``hang`` are bugs.
"""

from __future__ import annotations

import io
import json
import os
import struct
import subprocess
import sys
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
WORKER = HERE / "fuzz_worker.py"

GOOD_OUTCOMES = ("loaded", "refused")
BAD_OUTCOMES = ("unexpected", "inspect_traceback", "nan", "bad_message", "crash", "hang")
KINDS = ("vsb", "sprites", "vtx")


# ------------------------------------------------------------------ seed files

def make_seed_files(folder) -> dict[str, Path]:
    """Small, valid files of each kind, made by the project's own generators.

    The bundle is a real ``vsprite build`` of synthetic fish (so its metadata has
    every key the build writes, stats and options included), with its tiles and
    background deflated; the ``.sprites`` file is its input; the ``.vtx`` holds
    every optional array (symmetry, loop) and a cross-fade.
    """
    from vsprite.texture import save_texture
    from vsprite.precompute.extract import SpriteSet, save_sprites
    from vsprite.precompute.graph import BuildOptions, build_bundle
    from vsprite.precompute.graph.synthetic import swimming_sprites

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fish = swimming_sprites(n_sprites=120, tile=16, seed=5)
    w, h = fish.meta["frame_size"]
    arrays = fish.arrays()
    arrays["background"] = np.full((h, w, 3), 40, np.uint8)
    # What `vsprite extract` adds on a floor: the camera (which the build turns
    # into the bundle's ``camera``) and the counts the report reads.
    meta = dict(fish.meta, horizon_row=-40.0, focal_px=300.0,
                image_centre=[(w - 1) / 2, (h - 1) / 2], mirrored_sprites=0,
                dropped_fragments=1, dropped_merged=0, dropped_sprites=2, ghost_blobs=0,
                plate_repaired_px=0, plate_unresolved_px=0, depth_cue="row")
    sprites = SpriteSet(meta, arrays)
    paths = {"sprites": folder / "seed.sprites", "vsb": folder / "seed.vsb",
             "vtx": folder / "seed.vtx"}
    save_sprites(paths["sprites"], sprites.meta, sprites.arrays())
    build_bundle(sprites, BuildOptions(compress=True), progress=False).save(paths["vsb"])

    n = 12
    frames = np.zeros((n, 12, 16, 3), np.uint8)
    frames[..., 0] = (np.arange(n) * 20)[:, None, None]
    edges = [(i, i + 1, 0.0) for i in range(n - 1)] + [(n - 1, 0, 1.0), (5, 2, 0.5), (8, 3, 2.0)]
    edges.sort()
    offsets = np.zeros(n + 1, np.int64)
    np.add.at(offsets, [e[0] + 1 for e in edges], 1)
    offsets = np.cumsum(offsets)
    texture_arrays = {
        "frames": frames, "edge_offsets": offsets,
        "edge_target": np.array([e[1] for e in edges], np.int32),
        "edge_cost": np.array([e[2] for e in edges], np.float32),
        "value": np.linspace(0.0, 1.0, n).astype(np.float32),
        "symmetry": np.r_[1.0, np.zeros(4), 0.5, np.zeros(n - 8), 0.7, 1.0].astype(np.float32),
        "loop_frames": np.array([2, 3, 4, 5], np.int32),
        "loop_cost": np.array([0, 0, 0, 0.5], np.float32),
    }
    texture_meta = {"fps": 20.0, "alpha": 0.9, "sigma": 1.0, "p": 1.0, "mode": "random",
                    "start": 1, "future_cost": True, "crossfade": 2, "fade_cost": 0.1,
                    "reversal_increment": 0.1, "frame_offset": 0, "source": "fuzz seed",
                    "stats": {"jumps": 3}}
    save_texture(paths["vtx"], texture_meta, texture_arrays)
    return paths


# ------------------------------------------------------------------ zip plumbing

@dataclass
class Member:
    name: str
    data: bytes
    method: int


def members_of(blob: bytes) -> list[Member]:
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        return [Member(i.filename, zf.read(i), i.compress_type) for i in zf.infolist()]


def zip_bytes(members: list[Member]) -> bytes:
    """A plain zip of ``members`` (32-bit headers, so their fields are easy to patch)."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        for m in members:
            info = zipfile.ZipInfo(m.name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = m.method
            zf.writestr(info, m.data)
    return out.getvalue()


def header_offsets(blob: bytes) -> list[tuple[str, int, int]]:
    """``(name, local header offset, central header offset)`` of every member."""
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        infos = zf.infolist()
        pos = zf.start_dir
    out = []
    for info in infos:
        out.append((info.filename, info.header_offset, pos))
        n, m, k = struct.unpack_from("<3H", blob, pos + 28)
        pos += 46 + n + m + k
    return out


def _put(blob: bytearray, offset: int, fmt: str, value) -> None:
    struct.pack_into(fmt, blob, offset, value)


def npy_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.ascontiguousarray(array), allow_pickle=False)
    return buf.getvalue()


def load_npy(data: bytes) -> np.ndarray:
    return np.lib.format.read_array(io.BytesIO(data), allow_pickle=False)


# ------------------------------------------------------------------ mutations

def _pick_member(members, rng, npy_only=False):
    pool = [m for m in members if m.name.endswith(".npy")] if npy_only else members
    return pool[int(rng.integers(len(pool)))]


def _meta_of(members) -> tuple[Member, dict]:
    m = next(x for x in members if x.name == "meta.json")
    return m, json.loads(m.data)


def _meta_keys(meta: dict) -> list[str]:
    """Keys worth mutating: every top-level key, and a few nested ones the reports read."""
    keys = [k for k in meta if k not in ("format",)]
    for outer, inner in (("options", "weights"), ("options", "seed"), ("stats", "sprites_in"),
                         ("stats", "rollout_heading_error_deg")):
        if isinstance(meta.get(outer), dict) and inner in meta[outer]:
            keys.append(f"{outer}.{inner}")
    return keys


def _set_key(meta: dict, key: str, value):
    if "." in key:
        outer, inner = key.split(".")
        meta[outer][inner] = value
    else:
        meta[key] = value


class _Raw:
    """A JSON fragment inserted verbatim (``Infinity``, ``1e999``, ``10**400``)."""

    def __init__(self, text):
        self.text = text


def _dump_meta(meta: dict) -> bytes:
    raws = {}

    def swap(obj):
        if isinstance(obj, _Raw):
            token = f"@@raw{len(raws)}@@"
            raws[token] = obj.text
            return token
        if isinstance(obj, dict):
            return {k: swap(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [swap(v) for v in obj]
        return obj

    text = json.dumps(swap(meta))
    for token, raw in raws.items():
        text = text.replace(json.dumps(token), raw)
    return text.encode()


def _with_meta(members, meta) -> bytes:
    m, _ = _meta_of(members)
    m.data = meta if isinstance(meta, bytes) else _dump_meta(meta)
    return zip_bytes(members)


WRONG_TYPES = ["5", "abc", "", [], [1, 2], {}, {"a": 1}, True, False, None]
OUT_OF_RANGE = [_Raw("1" + "0" * 400), _Raw("-" + "1" + "0" * 400), _Raw("Infinity"),
                _Raw("-Infinity"), _Raw("NaN"), _Raw("1e999"), 1e308, -1e308, 0, -1, -0.5,
                1e-308, 2 ** 31 - 1, 2 ** 63, 2 ** 64 + 1, 1e30, 0.5, 1.5, 1000001]


def mutate_method(blob, rng):
    """Set a member's compression method to an id zipfile cannot (or should not) read."""
    members = members_of(blob)
    raw = bytearray(zip_bytes(members))
    name, local, central = header_offsets(bytes(raw))[int(rng.integers(len(members)))]
    method = int(rng.choice([1, 6, 9, 12, 14, 93, 95, 98, 99, 0xFFFF]))
    where = rng.integers(3)
    if where in (0, 2):
        _put(raw, local + 8, "<H", method)
    if where in (1, 2):
        _put(raw, central + 10, "<H", method)
    return bytes(raw)


def mutate_flags(blob, rng):
    """Set general-purpose flag bits: encrypted, strong encryption, patched data, ..."""
    members = members_of(blob)
    raw = bytearray(zip_bytes(members))
    name, local, central = header_offsets(bytes(raw))[int(rng.integers(len(members)))]
    bits = int(rng.choice([0x1, 0x2, 0x4, 0x8, 0x10, 0x20, 0x40, 0x41, 0x800, 0x2000, 0xFFFF]))
    where = rng.integers(3)
    for off in ([local + 6] if where == 0 else [central + 8] if where == 1
                else [local + 6, central + 8]):
        old = struct.unpack_from("<H", raw, off)[0]
        _put(raw, off, "<H", old | bits)
    return bytes(raw)


def mutate_meta_type(blob, rng):
    """Replace a metadata value with one of the wrong type."""
    members = members_of(blob)
    _, meta = _meta_of(members)
    keys = _meta_keys(meta)
    key = keys[int(rng.integers(len(keys)))]
    _set_key(meta, key, WRONG_TYPES[int(rng.integers(len(WRONG_TYPES)))])
    return _with_meta(members, meta)


def mutate_meta_range(blob, rng):
    """Replace a metadata number with an out-of-range one (10**400, inf, 1e308, 0, ...)."""
    members = members_of(blob)
    _, meta = _meta_of(members)
    keys = _meta_keys(meta)
    key = keys[int(rng.integers(len(keys)))]
    value = OUT_OF_RANGE[int(rng.integers(len(OUT_OF_RANGE)))]
    if key == "rollout_heading_error_deg" or key.endswith(".rollout_heading_error_deg"):
        value = [value, 1.0]
    if key.endswith(".weights"):
        value = {"image": value}
    _set_key(meta, key, value)
    return _with_meta(members, meta)


def mutate_meta_drop(blob, rng):
    """Leave out a metadata key."""
    members = members_of(blob)
    _, meta = _meta_of(members)
    keys = [k for k in meta]
    meta.pop(keys[int(rng.integers(len(keys)))])
    return _with_meta(members, meta)


def mutate_meta_document(blob, rng):
    """A ``meta.json`` that is not an object, not JSON, not UTF-8, or nested absurdly."""
    members = members_of(blob)
    _, meta = _meta_of(members)
    choice = int(rng.integers(9))
    if choice == 0:
        doc = b"[1, 2, 3]"
    elif choice == 1:
        doc = b'"vsprite"'
    elif choice == 2:
        doc = b"42"
    elif choice == 3:
        doc = b"null"
    elif choice == 4:
        doc = b"{" + b"\xff\xfe" * 8 + b"}"
    elif choice == 5:
        doc = _dump_meta(meta)[: int(rng.integers(1, 40))]
    elif choice == 6:
        depth = int(rng.choice([40, 5000, 200000]))
        meta["stats"] = _Raw("[" * depth + "]" * depth)
        doc = _dump_meta(meta)
    elif choice == 7:
        meta["stats"] = _Raw("9" * 5000)  # beyond Python's int parsing limit
        doc = _dump_meta(meta)
    else:
        doc = _dump_meta(meta) + b" trailing"
    return _with_meta(members, doc)


def mutate_byte_flip_zip(blob, rng):
    """Flip bytes in the zip structure: local headers, central directory, end record."""
    raw = bytearray(blob)
    offsets = header_offsets(blob)
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        start_dir = zf.start_dir
    regions = []
    for _, local, _ in offsets:  # the fixed header, the name and the (zip64) extra field
        n, k = struct.unpack_from("<2H", blob, local + 26)
        regions.append((local, local + 30 + n + k))
    regions.append((start_dir, len(raw)))
    for _ in range(int(rng.integers(1, 4))):
        a, b = regions[int(rng.integers(len(regions)))]
        pos = int(rng.integers(a, b))
        raw[pos] ^= 1 << int(rng.integers(8)) if rng.random() < 0.7 else int(rng.integers(1, 256))
    return bytes(raw)


def mutate_npy_header(blob, rng):
    """Change bytes of a ``.npy`` header (dtype, shape, magic, length), CRC kept valid."""
    members = members_of(blob)
    m = _pick_member(members, rng, npy_only=True)
    data = bytearray(m.data)
    header_end = 10 + struct.unpack_from("<H", data, 8)[0]
    choice = int(rng.integers(4))
    if choice == 0:
        for _ in range(int(rng.integers(1, 4))):
            pos = int(rng.integers(0, header_end))
            data[pos] ^= 1 << int(rng.integers(8))
    else:
        header = np.lib.format.read_array_header_1_0(io.BytesIO(bytes(data[8:header_end])))
        shape, fortran, dtype = header
        new = {1: "{'descr': '<f8', 'fortran_order': False, 'shape': %r, }" % (shape,),
               2: "{'descr': %r, 'fortran_order': %s, 'shape': %r, }" % (
                   dtype.str, not fortran, tuple(s + int(rng.integers(-1, 3)) for s in shape)),
               3: "{'descr': 'O', 'fortran_order': False, 'shape': (3,), }"}[choice]
        text = new.encode("latin1")
        text += b" " * (-(len(text) + 11) % 64) + b"\n"
        head = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text
        data = bytearray(head) + data[header_end:]
    m.data = bytes(data)
    return zip_bytes(members)


def mutate_byte_flip_data(blob, rng):
    """Flip bytes in an array's data with the CRC recomputed: values no check expects."""
    members = members_of(blob)
    m = _pick_member(members, rng, npy_only=True)
    data = bytearray(m.data)
    header_end = 10 + struct.unpack_from("<H", data, 8)[0]
    if len(data) > header_end:
        for _ in range(int(rng.integers(1, 6))):
            pos = int(rng.integers(header_end, len(data)))
            data[pos] ^= 1 << int(rng.integers(8))
    m.data = bytes(data)
    return zip_bytes(members)


def mutate_array_values(blob, rng):
    """Extreme values in an array: huge, negative, NaN, out-of-range indices, big ids."""
    members = members_of(blob)
    m = _pick_member(members, rng, npy_only=True)
    arr = load_npy(m.data).copy()
    if arr.size:
        flat = arr.reshape(-1)
        i = int(rng.integers(flat.size))
        if arr.dtype.kind == "f":
            flat[i] = rng.choice([np.nan, np.inf, -np.inf, 3e38, -3e38, 1e30, 1e7, -1.0, 0.0])
        elif arr.dtype.kind in "iu":
            info = np.iinfo(arr.dtype)
            pick = int(rng.integers(4))
            if pick == 0:
                flat[-1] = info.max  # e.g. the last run id 2**31-1
            elif pick == 1:
                flat[i] = info.max
            elif pick == 2 and info.min < 0:
                flat[i] = -1
            else:
                flat[i] = flat[i] + 1 if flat[i] < info.max else 0
    m.data = npy_bytes(arr)
    return zip_bytes(members)


def mutate_array_shape(blob, rng):
    """Drop an array, or replace it with one of another dtype or shape."""
    members = members_of(blob)
    m = _pick_member(members, rng, npy_only=True)
    arr = load_npy(m.data)
    choice = int(rng.integers(4))
    if choice == 0:
        members.remove(m)
    elif choice == 1:
        m.data = npy_bytes(arr.astype(np.float64 if arr.dtype.kind != "f" else np.int64))
    elif choice == 2:
        m.data = npy_bytes(arr[: max(arr.shape[0] - 1, 0)] if arr.ndim else arr)
    else:
        m.data = npy_bytes(np.zeros((0,) + arr.shape[1:], arr.dtype))
    return zip_bytes(members)


_BOMB_CACHE: dict[tuple, bytes] = {}
#: Zeros behind a bomb's .npy header: deflated at ~1000:1 to about 64 KB.
BOMB_BYTES = 64 << 20


def _bomb_stream(head: bytes, zeros: int) -> bytes:
    """Raw deflate (as in a zip member) of ``head`` followed by ``zeros`` zero bytes."""
    key = (head, zeros)
    if key not in _BOMB_CACHE:
        comp = zlib.compressobj(9, zlib.DEFLATED, -15)
        parts = [comp.compress(head)]
        chunk = bytes(1 << 20)
        parts += [comp.compress(chunk) for _ in range(zeros >> 20)]
        parts += [comp.compress(bytes(zeros & ((1 << 20) - 1))), comp.flush()]
        _BOMB_CACHE[key] = b"".join(parts)
    return _BOMB_CACHE[key]


def mutate_zip_bomb(blob, rng):
    """A member that inflates far beyond what it should: honest, lying and absurd sizes.

    The member's compressed bytes are a ``.npy`` header and deflated zeros. Its
    header claims the matching huge shape (choice 0), or its zip headers claim
    the old small size while the stream goes on inflating (1), or they claim
    4 GiB, more than deflate can make of so few bytes (2).
    """
    members = members_of(blob)
    m = _pick_member(members, rng, npy_only=True)
    arr = load_npy(m.data)
    row = arr.dtype.itemsize * int(np.prod(arr.shape[1:], dtype=np.int64)) if arr.ndim else 1
    shape = (BOMB_BYTES // max(row, 1),) + tuple(arr.shape[1:])
    head = npy_bytes(np.zeros((0,) + shape[1:], arr.dtype))
    head = head.replace(repr((0,) + shape[1:]).encode(), repr(shape).encode(), 1)
    head = _fix_npy_padding(head)
    zeros = int(np.prod(shape, dtype=np.int64)) * arr.dtype.itemsize
    stream = _bomb_stream(head, zeros)
    crc = zlib.crc32(head)
    chunk = bytes(1 << 20)
    for _ in range(zeros >> 20):
        crc = zlib.crc32(chunk, crc)
    crc = zlib.crc32(bytes(zeros & ((1 << 20) - 1)), crc)
    choice = int(rng.integers(3))
    declared = {0: len(head) + zeros, 1: len(m.data), 2: 0xFFFFFFFE}[choice]
    placeholder = Member(m.name, b"\0", zipfile.ZIP_DEFLATED)
    raw = zip_bytes([x if x is not m else placeholder for x in members])
    return _splice_member(raw, m.name, stream, crc, declared)


def _fix_npy_padding(head: bytes) -> bytes:
    hlen = struct.unpack_from("<H", head, 8)[0]
    text = head[10:10 + hlen].rstrip(b"\n").rstrip(b" ")
    text += b" " * (-(len(text) + 11) % 64) + b"\n"
    return head[:8] + struct.pack("<H", len(text)) + text


def _splice_member(raw: bytes, name: str, stream: bytes, crc: int, declared: int) -> bytes:
    """Replace member ``name``'s data in ``raw`` by ``stream`` and rewrite all offsets."""
    offsets = header_offsets(raw)
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        infos = {i.filename: i for i in zf.infolist()}
        start_dir = zf.start_dir
    info = infos[name]
    local = info.header_offset
    n, k = struct.unpack_from("<2H", raw, local + 26)
    data_at = local + 30 + n + k
    old_len = info.compress_size
    grow = len(stream) - old_len
    out = bytearray(raw[:data_at] + stream + raw[data_at + old_len:])
    _put(out, local + 14, "<L", crc & 0xFFFFFFFF)
    _put(out, local + 18, "<L", len(stream))
    _put(out, local + 22, "<L", declared)
    for member, loc, central in offsets:
        c = central + grow
        if member == name:
            _put(out, c + 16, "<L", crc & 0xFFFFFFFF)
            _put(out, c + 20, "<L", len(stream))
            _put(out, c + 24, "<L", declared)
        if loc > local:
            _put(out, c + 42, "<L", loc + grow)
    eocd = out.rfind(b"PK\x05\x06")
    _put(out, eocd + 16, "<L", start_dir + grow)
    return bytes(out)


def mutate_truncate(blob, rng):
    """Cut the file short (or, rarely, append garbage)."""
    if rng.random() < 0.15:
        return blob + bytes(rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8))
    return blob[: int(rng.integers(0, len(blob)))]


MUTATIONS = {
    "method": mutate_method,
    "flags": mutate_flags,
    "meta_type": mutate_meta_type,
    "meta_range": mutate_meta_range,
    "meta_drop": mutate_meta_drop,
    "meta_document": mutate_meta_document,
    "zip_bomb": mutate_zip_bomb,
    "byte_flip_zip": mutate_byte_flip_zip,
    "npy_header": mutate_npy_header,
    "byte_flip_data": mutate_byte_flip_data,
    "array_values": mutate_array_values,
    "array_shape": mutate_array_shape,
    "truncate": mutate_truncate,
}
#: Relative frequency: the cheap, high-yield ones more often; bombs (256 MiB of
#: zeros to deflate once per process) less.
WEIGHTS = {"zip_bomb": 0.4, "meta_range": 2.0, "meta_type": 2.0, "array_values": 1.5}


def mutants(seeds: dict[str, Path], folder, count_per_kind: int, seed: int):
    """Write ``count_per_kind`` mutants of each seed file; yield ``(kind, mutation, path)``.

    Round-robin over the mutations (weighted), each mutant drawn from its own
    ``numpy`` generator seeded by ``(seed, kind, index)``: the same arguments
    give the same files.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = list(MUTATIONS)
    p = np.array([WEIGHTS.get(n, 1.0) for n in names])
    p /= p.sum()
    for k, kind in enumerate(KINDS):
        blob = Path(seeds[kind]).read_bytes()
        for i in range(count_per_kind):
            rng = np.random.default_rng([seed, k, i])
            # Every mutation once first, then drawn by weight.
            pick = i if i < len(names) else int(rng.choice(len(names), p=p))
            name = names[pick]
            data = MUTATIONS[name](blob, rng)
            path = folder / f"{kind}-{i:05d}-{name}.{kind}"
            path.write_bytes(data)
            yield kind, name, path


# ------------------------------------------------------------------ the worker pool

class WorkerPool:
    """A few long-lived ``fuzz_worker.py`` subprocesses, each loading one file at a time."""

    def __init__(self, workers: int = 2, timeout: float = 120.0, inspect: bool = True,
                 plots: bool = False):
        self.size = workers
        self.timeout = timeout
        self.inspect = inspect
        self.plots = plots
        self._procs = [self._start() for _ in range(workers)]

    def _start(self):
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]),
            NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
        args = [sys.executable, str(WORKER)] + ([] if self.inspect else ["--no-inspect"]) \
            + (["--plots"] if self.plots else [])
        return subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=env, cwd=str(ROOT),
                                bufsize=1)

    def run(self, jobs):
        """Run ``(kind, mutation, path)`` jobs; yield ``(job, result dict)`` as they finish."""
        import selectors

        jobs = list(jobs)
        busy: dict[int, tuple] = {}
        sel = selectors.DefaultSelector()
        for w, proc in enumerate(self._procs):
            sel.register(proc.stdout, selectors.EVENT_READ, w)
        pending = list(reversed(jobs))
        import time

        started: dict[int, float] = {}

        def feed(w):
            if pending:
                job = pending.pop()
                busy[w] = job
                started[w] = time.monotonic()
                self._procs[w].stdin.write(json.dumps({"kind": job[0], "path": str(job[2])}) + "\n")
                self._procs[w].stdin.flush()

        for w in range(self.size):
            feed(w)
        while busy:
            events = sel.select(timeout=1.0)
            now = time.monotonic()
            for key, _ in events:
                w = key.data
                line = self._procs[w].stdout.readline()
                job = busy.pop(w, None)
                if job is None:
                    continue
                if line:
                    yield job, json.loads(line)
                else:  # the worker died: a crash (segfault, abort, out of memory)
                    proc = self._procs[w]
                    proc.wait()
                    err = proc.stderr.read()[-2000:]
                    yield job, {"outcome": "crash", "detail": f"exit {proc.returncode}: {err}"}
                    sel.unregister(proc.stdout)
                    self._procs[w] = self._start()
                    sel.register(self._procs[w].stdout, selectors.EVENT_READ, w)
                feed(w)
            for w in list(busy):
                if now - started[w] > self.timeout:
                    job = busy.pop(w)
                    proc = self._procs[w]
                    proc.kill()
                    proc.wait()
                    sel.unregister(proc.stdout)
                    yield job, {"outcome": "hang", "detail": f"> {self.timeout:g} s"}
                    self._procs[w] = self._start()
                    sel.register(self._procs[w].stdout, selectors.EVENT_READ, w)
                    feed(w)

    def close(self):
        for proc in self._procs:
            try:
                proc.stdin.close()
                proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            for stream in (proc.stdout, proc.stderr):
                stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
