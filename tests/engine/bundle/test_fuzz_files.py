"""A corrupt or hostile file never gets past the loader (issue 17).

Two halves:

- a seeded fuzz run (``fuzz_kit``): a few hundred mutants of each file kind,
  each loaded in a worker subprocess and, when it loads, stepped, rendered
  (headless EGL) and inspected. Every mutant must load and give finite results,
  or be refused with one line of the project's own error;
- one test per defect the fuzzer found, each on a single hand-made file, so a
  regression names itself.
"""

from __future__ import annotations

import collections
import json
import struct
import subprocess
import sys
import tracemalloc
import zipfile
import zlib

import numpy as np
import pytest

import fuzz_kit as fk
from vsprite.bundle import load_bundle
from vsprite.errors import BundleError
from vsprite.texture import load_texture
from vsprite.precompute.extract import load_sprites

PER_KIND = 250
SEED = 17


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return fk.make_seed_files(tmp_path_factory.mktemp("fuzz-seeds"))


@pytest.fixture(scope="module")
def fuzz_results(seeds, tmp_path_factory):
    """``{(kind, mutation, path): result}`` for every mutant of the seeded run."""
    jobs = list(fk.mutants(seeds, tmp_path_factory.mktemp("fuzz-mutants"), PER_KIND, SEED))
    with fk.WorkerPool(workers=2) as pool:
        return dict(pool.run(jobs))


@pytest.mark.parametrize("kind", fk.KINDS)
def test_every_mutant_loads_and_runs_or_is_refused_in_one_line(fuzz_results, kind):
    results = {job: r for job, r in fuzz_results.items() if job[0] == kind}
    assert len(results) == PER_KIND
    bad = [f"{job[2].name}: {r['outcome']}: {r.get('detail', '')[-400:]}"
           for job, r in results.items() if r["outcome"] not in fk.GOOD_OUTCOMES]
    assert not bad, f"{len(bad)} of {len(results)} mutants misbehaved:\n" + "\n".join(bad[:5])
    # The run proves something only if both sides happened, for every mutation.
    outcomes = collections.Counter(r["outcome"] for r in results.values())
    assert outcomes["loaded"] >= 10 and outcomes["refused"] >= 50, outcomes
    assert {job[1] for job in results} == set(fk.MUTATIONS)


def test_refusals_name_the_file_and_the_problem(fuzz_results):
    refusals = [(job[2], r["detail"]) for job, r in fuzz_results.items()
                if r["outcome"] == "refused"]
    for path, message in refusals:
        assert message.startswith(f"{path}: ") and "\n" not in message


# ----------------------------------------------------------------- one per defect

def _members(path):
    return fk.members_of(path.read_bytes())


def _write(path, members):
    path.write_bytes(fk.zip_bytes(members))
    return path


def _with_meta(seed_path, out, **changes):
    members = _members(seed_path)
    meta_member = next(m for m in members if m.name == "meta.json")
    meta = json.loads(meta_member.data)
    meta.update(changes)
    meta_member.data = fk._dump_meta(meta)
    return _write(out, members)


def _loader(kind):
    return {"vsb": load_bundle, "vtx": load_texture, "sprites": load_sprites}[kind]


def _refused(kind, path, *words):
    with pytest.raises(BundleError) as info:
        _loader(kind)(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    for word in words:
        assert word in message, message
    return message


@pytest.mark.parametrize("method", [1, 9, 99])
@pytest.mark.parametrize("kind", fk.KINDS)
def test_a_member_with_an_unsupported_compression_method_is_refused(seeds, tmp_path, kind,
                                                                      method):
    raw = bytearray(fk.zip_bytes(_members(seeds[kind])))
    name, local, central = fk.header_offsets(bytes(raw))[1]
    fk._put(raw, local + 8, "<H", method)
    fk._put(raw, central + 10, "<H", method)
    path = tmp_path / f"bad.{kind}"
    path.write_bytes(bytes(raw))
    _refused(kind, path, name, f"method {method}")


@pytest.mark.parametrize("bits, what", [(0x1, "encrypted"), (0x20, "flag bits"),
                                        (0x40, "encrypted")])
def test_a_member_with_flag_bits_the_writer_never_sets_is_refused(seeds, tmp_path, bits, what):
    raw = bytearray(fk.zip_bytes(_members(seeds["vsb"])))
    name, local, central = fk.header_offsets(bytes(raw))[2]
    for offset in (local + 6, central + 8):
        fk._put(raw, offset, "<H", bits)
    path = tmp_path / "flags.vsb"
    path.write_bytes(bytes(raw))
    _refused("vsb", path, name, what)


@pytest.mark.parametrize("kind, key, value", [
    ("vsb", "sigma", "hot"), ("vsb", "tile_scale", [1.0]), ("vsb", "blend_frames", "5"),
    ("vsb", "stats", 3), ("vsb", "options", {"seed": "x"}), ("vsb", "still_speed", None),
    ("vtx", "start", None), ("vtx", "crossfade", "2"), ("vtx", "fade_cost", [0]),
    ("sprites", "fps", "25"), ("sprites", "frame_size", 640), ("sprites", "tile_scale", True),
])
def test_metadata_of_the_wrong_type_is_refused_at_load(seeds, tmp_path, kind, key, value):
    path = _with_meta(seeds[kind], tmp_path / f"bad.{kind}", **{key: value})
    _refused(kind, path, key)


@pytest.mark.parametrize("kind, key, value", [
    ("vsb", "sigma", fk._Raw("1" + "0" * 400)), ("vsb", "sigma", fk._Raw("Infinity")),
    ("vsb", "tile_scale", 1e308), ("vsb", "tile_scale", 0), ("vsb", "fps", 0),
    ("vsb", "fps", -25.0), ("vsb", "alpha", fk._Raw("NaN")), ("vsb", "blend_frames", -1),
    ("vtx", "start", fk._Raw("1" + "0" * 400)), ("vtx", "crossfade", fk._Raw("Infinity")),
    ("vtx", "fps", 0), ("vtx", "sigma", 1e-308), ("vtx", "reversal_increment", -0.5),
    ("sprites", "fps", 0), ("sprites", "tile_scale", 0), ("sprites", "tile_scale", 1e308),
    ("sprites", "frames_read", fk._Raw("-1")),
])
def test_out_of_range_metadata_is_refused_at_load(seeds, tmp_path, kind, key, value):
    path = _with_meta(seeds[kind], tmp_path / f"bad.{kind}", **{key: value})
    _refused(kind, path, key)


@pytest.mark.parametrize("document", [b"[1, 2]", b"42", b"null", b"\xff\xfe{}",
                                      b"[" * 100_000 + b"]" * 100_000])
def test_a_meta_json_that_is_not_an_object_is_refused(seeds, tmp_path, document):
    members = _members(seeds["vtx"])
    next(m for m in members if m.name == "meta.json").data = document
    _refused("vtx", _write(tmp_path / "bad.vtx", members), "meta.json")


def test_a_zip_bomb_is_refused_before_it_is_inflated(seeds, tmp_path):
    """Tiles whose honest headers claim 64 MiB (N far from the other arrays' N)."""
    members = _members(seeds["vsb"])
    tiles = next(m for m in members if m.name == "tiles.npy")
    shape = (fk.BOMB_BYTES // (16 * 16 * 4), 16, 16, 4)
    head = fk.npy_bytes(np.zeros((0, 16, 16, 4), np.uint8))
    head = fk._fix_npy_padding(head.replace(b"(0, 16, 16, 4)", repr(shape).encode(), 1))
    crc = zlib.crc32(head)
    for _ in range(fk.BOMB_BYTES >> 20):
        crc = zlib.crc32(bytes(1 << 20), crc)
    placeholder = fk.Member("tiles.npy", b"\0", zipfile.ZIP_DEFLATED)
    raw = fk.zip_bytes([m if m is not tiles else placeholder for m in members])
    raw = fk._splice_member(raw, "tiles.npy", fk._bomb_stream(head, fk.BOMB_BYTES), crc,
                            len(head) + fk.BOMB_BYTES)
    path = tmp_path / "bomb.vsb"
    path.write_bytes(raw)
    assert path.stat().st_size < fk.BOMB_BYTES // 200
    tracemalloc.start()
    try:
        _refused("vsb", path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < fk.BOMB_BYTES // 8, f"peak {peak / 2**20:.0f} MiB while refusing a bomb"


def test_a_member_that_claims_more_than_deflate_can_make_is_refused(seeds, tmp_path):
    raw = bytearray(fk.zip_bytes(_members(seeds["vtx"])))
    name, local, central = [o for o in fk.header_offsets(bytes(raw)) if o[0] == "frames.npy"][0]
    fk._put(raw, local + 22, "<L", 0xFFFFFFFE)
    fk._put(raw, central + 24, "<L", 0xFFFFFFFE)
    path = tmp_path / "bomb.vtx"
    path.write_bytes(bytes(raw))
    _refused("vtx", path, "frames.npy", "zip bomb")


def test_a_damaged_deflate_stream_is_one_line(seeds, tmp_path):
    members = _members(seeds["vtx"])
    raw = bytearray(fk.zip_bytes(members))
    name, local, _ = [o for o in fk.header_offsets(bytes(raw)) if o[0] == "frames.npy"][0]
    n, k = struct.unpack_from("<2H", raw, local + 26)
    start = local + 30 + n + k
    raw[start + 4: start + 40] = bytes(36)  # the deflate blocks, not the zip headers
    path = tmp_path / "flipped.vtx"
    path.write_bytes(bytes(raw))
    _refused("vtx", path, "frames")


def test_a_huge_run_id_does_not_make_inspect_allocate_by_it(seeds, tmp_path):
    """A valid .sprites whose last run id is 2**31-1 (inspect once reserved 16 GiB)."""
    from vsprite.precompute.extract.report import summarise

    members = _members(seeds["sprites"])
    run = next(m for m in members if m.name == "run.npy")
    values = fk.load_npy(run.data).copy()
    values[-1] = 2 ** 31 - 1
    run.data = fk.npy_bytes(values)
    sprites = load_sprites(_write(tmp_path / "ids.sprites", members))
    tracemalloc.start()
    try:
        summary = summarise(sprites)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 64 << 20, f"peak {peak / 2**20:.0f} MiB"
    assert summary["runs"] == len(np.unique(values))


def test_a_bad_sprites_file_never_reaches_build(seeds, tmp_path):
    """fps = 0 once went through `vsprite build` into a bundle that divided by zero."""
    path = _with_meta(seeds["sprites"], tmp_path / "zero.sprites", fps=0)
    _refused("sprites", path, "fps")


@pytest.mark.parametrize("command", ["inspect", "build"])
def test_the_command_line_says_one_line_for_a_hostile_file(seeds, tmp_path, command):
    raw = bytearray(fk.zip_bytes(_members(seeds["sprites"])))
    name, local, central = fk.header_offsets(bytes(raw))[3]
    fk._put(raw, local + 8, "<H", 99)
    fk._put(raw, central + 10, "<H", 99)
    path = tmp_path / "method.sprites"
    path.write_bytes(bytes(raw))
    args = [sys.executable, "-m", "vsprite.precompute", command, str(path)]
    if command == "build":
        args += ["-o", str(tmp_path / "out.vsb")]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert str(path) in proc.stderr and "method 99" in proc.stderr
    assert not (tmp_path / "out.vsb").exists()
