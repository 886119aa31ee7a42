"""A World steps in a child forked after the parent ran parallel loops
(vsprite.kernel_threads): a user's ``multiprocessing`` with ``fork`` keeps its workers."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from vsprite import kernel_threads
from vsprite.bundle import default_bundle_path

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this system")

# The parent steps a large World on the parallel driver (so the threading layer
# has started and run loops), then four fork-children each step one in parallel.
_PROBE = """
import json, multiprocessing as mp, numba, numpy as np
from vsprite.bundle import load_bundle
from vsprite.sim import World
from vsprite import kernel_threads
from vsprite.bundle import default_bundle_path

bundle = load_bundle({path!r})  # the default fish

def trajectory(parallel):
    world = World(bundle, seed=4)
    world.add(3000, controller="flock")
    world.parallel = parallel
    world.step(4)
    return world.position.tolist()

if __name__ == "__main__":
    parent = trajectory(True)
    layer = numba.threading_layer()
    with mp.get_context("fork").Pool(2) as pool:
        children = pool.map(trajectory, [True] * 4, chunksize=1)
    print(json.dumps({{"layer": layer, "choice": kernel_threads.layer_choice(),
                      "same": all(c == parent for c in children)}}))
"""


def _run(tmp_path, env):
    script = tmp_path / "probe.py"
    script.write_text(_PROBE.format(path=str(default_bundle_path())))
    # A hung pool (a worker terminated) fails the test instead of the suite.
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, env=env)


def _env(**changes):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    env.update(changes)
    return env


def test_fork_children_step_a_world_on_the_default_layer(tmp_path):
    done = _run(tmp_path, _env())
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["same"], out
    if kernel_threads.layer_choice() == "tbb":
        assert out["layer"] == "tbb" and out["choice"] == "tbb"
    assert "fork() called" not in done.stderr


def test_a_child_forked_after_gnu_openmp_steps_on_the_serial_drivers(tmp_path):
    """The user's own choice of GNU OpenMP is kept; the World then steps a forked
    child on one thread, with the same bits, instead of being terminated."""
    try:
        from numba.np.ufunc import omppool
    except ImportError:
        pytest.skip("numba has no OpenMP layer here")
    if getattr(omppool, "openmp_vendor", "") != "GNU":
        pytest.skip("the OpenMP here is not GNU's")
    done = _run(tmp_path, _env(NUMBA_THREADING_LAYER="omp"))
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out == {"layer": "omp", "choice": "user", "same": True}
