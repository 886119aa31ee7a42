"""Loading and saving .vtx files: round trips, validation, one-line errors."""

import zipfile

import numpy as np
import pytest
from texture_testkit import make_texture

from vsprite.bundle import TEXTURE_SCHEMA, read_meta, write_container
from vsprite.errors import BundleError
from vsprite.texture import load_texture, save_texture


def test_round_trip_keeps_every_array_and_is_byte_identical(tmp_path):
    n = 8
    tex = make_texture(n, mode="loop", loop=[2, 3, 4, 5, 2, 3], loop_cost=[0, 0, 0, 0.5, 0, 0],
                       symmetry=np.r_[1.0, np.zeros(n - 2), 1.0], crossfade=2, start=3)
    a, b = tmp_path / "a.vtx", tmp_path / "b.vtx"
    tex.save(a)
    tex.save(b)
    assert a.read_bytes() == b.read_bytes()
    back = load_texture(a)
    for name, value in tex.arrays().items():
        np.testing.assert_array_equal(back.arrays()[name], value)
    assert back.mode == "loop" and back.start == 3 and back.crossfade == 2
    assert back.modes == ("random", "loop", "symmetric", "hybrid")
    assert read_meta(a)["kind"] == "texture"
    with zipfile.ZipFile(a) as zf:  # frames are deflated, the graph stored
        assert zf.getinfo("frames.npy").compress_type == zipfile.ZIP_DEFLATED


def _arrays(tex):
    return dict(tex.arrays())


@pytest.mark.parametrize("change, message", [
    (lambda m, a: a.update(edge_target=a["edge_target"] + 100), "outside"),
    (lambda m, a: a.update(edge_offsets=np.r_[a["edge_offsets"][:2], a["edge_offsets"][1:]]),
     "entries"),
    (lambda m, a: m.update(mode="loop"), "loop_frames"),
    (lambda m, a: m.update(mode="symmetric"), "symmetry"),
    (lambda m, a: a.update(symmetry=np.full(6, 2.0, np.float32)), "above 1"),
    (lambda m, a: m.update(alpha=1.5), "alpha"),
    (lambda m, a: m.update(start=99), "start frame"),
    (lambda m, a: a.update(value=np.full(6, np.nan, np.float32)), "NaN"),
    (lambda m, a: m.update(sigma="hot"), "not a number"),
    (lambda m, a: m.update(fps=0), "fps"),
    (lambda m, a: m.update(mode="sideways"), "unknown playback mode"),
])
def test_invalid_files_are_refused_in_one_line(tmp_path, change, message):
    tex = make_texture(6)
    meta, arrays = dict(tex.meta), _arrays(tex)
    change(meta, arrays)
    path = tmp_path / "bad.vtx"
    # Write without the schema so the bad content reaches the file; the reader refuses it.
    write_container(path, "texture", meta, arrays)
    with pytest.raises(BundleError, match=message) as info:
        load_texture(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(BundleError):
        save_texture(tmp_path / "never.vtx", meta, arrays)
    assert not (tmp_path / "never.vtx").exists()


def test_other_files_are_refused(tmp_path):
    junk = tmp_path / "junk.vtx"
    junk.write_bytes(b"not a zip at all")
    with pytest.raises(BundleError, match="not a vsprite file"):
        load_texture(junk)
    bundle_like = tmp_path / "other.vtx"
    write_container(bundle_like, "bundle", {"fps": 1}, {"x": np.zeros(3)})
    with pytest.raises(BundleError, match="expected a 'texture' file"):
        load_texture(bundle_like)
    with pytest.raises(BundleError, match="no such file"):
        load_texture(tmp_path / "missing.vtx")


def test_schema_lists_the_loop_and_symmetry_arrays():
    assert {"frames", "edge_offsets", "edge_target", "edge_cost", "value", "symmetry",
            "loop_frames", "loop_cost"} <= set(TEXTURE_SCHEMA.arrays)
