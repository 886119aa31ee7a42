"""`vsprite build` on a Dask cluster writes the same bundle as in-process."""

from __future__ import annotations

import pytest

from vsprite.errors import VspriteError
from vsprite.precompute.graph import BuildOptions, build_bundle, cluster, dask_chunk_mapper
from vsprite.precompute.graph.synthetic import swimming_sprites

distributed = pytest.importorskip(
    "distributed", reason="dask.distributed is not installed (pip install "
                          "'video-sprites[distributed]'; CI installs it with the dev extra)")


@pytest.fixture(scope="module")
def sprites():
    return swimming_sprites(700, tile=32, seed=2)


def test_local_cluster_of_two_workers_writes_the_same_bundle_bytes(sprites, tmp_path):
    local = build_bundle(sprites, BuildOptions(), source="fish.sprites", progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as lc, \
            distributed.Client(lc) as client:
        calls = []
        mapper = dask_chunk_mapper(client)

        def counting(problem):
            parts = mapper(problem)
            calls.append(len(parts))
            return parts

        remote = build_bundle(sprites, BuildOptions(), source="fish.sprites", progress=False,
                              map_chunks=counting)
        assert calls and calls[0] >= 2  # the rows really went out as several tasks
        assert sum(client.run(lambda: 1).values()) == 2
    a = local.save(tmp_path / "local.vsb").read_bytes()
    b = remote.save(tmp_path / "remote.vsb").read_bytes()
    assert a == b


def test_in_process_needs_no_dask():
    with cluster(None, None) as map_chunks:
        assert map_chunks is None


def test_unreachable_scheduler_is_one_line_error():
    with pytest.raises(VspriteError, match="--scheduler tcp://127.0.0.1:9: cannot connect"):
        with cluster("tcp://127.0.0.1:9", None, connect_timeout=1.0):
            pass


def test_scheduler_and_workers_together_are_refused():
    with pytest.raises(VspriteError, match="not both"):
        with cluster("tcp://127.0.0.1:9", 2):
            pass


def test_workers_option_runs_a_local_cluster_from_the_cli(sprites, tmp_path):
    """`vsprite build --workers 2` (worker processes) against the in-process build."""
    from vsprite.precompute.cli import main
    from vsprite.precompute.extract import save_sprites

    src = save_sprites(tmp_path / "fish.sprites", sprites.meta, sprites.arrays())
    assert main(["build", str(src), "-o", str(tmp_path / "a.vsb")]) == 0
    assert main(["build", str(src), "-o", str(tmp_path / "b.vsb"), "--workers", "2"]) == 0
    a, b = (tmp_path / "a.vsb").read_bytes(), (tmp_path / "b.vsb").read_bytes()
    assert len(a) == len(b) and a == b


def test_exact_with_a_cluster_is_refused_before_any_work(tmp_path, capsys):
    from vsprite.precompute.cli import main

    missing = tmp_path / "none.sprites"  # never read: the options fail first
    assert main(["build", str(missing), "--exact", "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--exact runs in-process" in err[0]
