"""The drivers: a world where nothing flocks never compiles the flocking passes
(the first `vsprite play` compiles less), and steps the same as before."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from vsprite.sim._choice import max_out_degree

_PROBE = """
import json, numpy as np
from vsprite.bundle import load_bundle
from vsprite.sim import World, _drivers
world = World(load_bundle({path!r}), seed=3)
world.add(2, controller="mouse")
world.set_pointer((40.0, 20.0, 0.0))
world.step(30)
before = [len(_drivers.run_steps_serial.signatures),
          len(_drivers.run_flocking_steps_serial.signatures)]
world.add(3, controller="flock")
world.step(5)
after = [len(_drivers.run_steps_serial.signatures),
         len(_drivers.run_flocking_steps_serial.signatures)]
print(json.dumps({{"before": before, "after": after}}))
"""


def test_a_world_without_flocking_compiles_no_flocking_pass(bundle):
    """Until a sprite flocks, the world steps with the driver that holds no grid
    or flocking pass, so those are neither compiled nor loaded."""
    # A fresh interpreter: a dispatcher holds a signature only once called
    # (compiled, or loaded from numba's cache) in that process.
    out = subprocess.run([sys.executable, "-c", _PROBE.format(path=str(bundle.path))],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    counts = json.loads(out.strip().splitlines()[-1])
    assert counts["before"] == [1, 0]
    assert counts["after"] == [1, 1]


def test_steps_are_the_same_whichever_driver_steps_them(bundle):
    """Mouse sprites alone, then with a flock beside them: the non-flocking
    sprites' walk does not depend on which serial driver stepped it, as long as
    nothing flocks near them (they start far apart)."""
    from vsprite.sim import World

    def walk(with_flock):
        world = World(bundle, seed=5)
        world.parallel = False
        ids = world.add(4, position=np.zeros((4, 3)), controller="scripted")
        world.set_goal(ids, np.radians([0.0, 90.0, 200.0, 300.0]))
        world.set_bounds(((-1e6,) * 3, (1e6,) * 3), wall_margin=0.0)
        if with_flock:
            world.add(3, position=np.full((3, 3), 5e5), controller="flock")
        shown = []
        for _ in range(60):
            world.step(1)
            shown.append(world.sprite[:4].copy())
        return np.array(shown)

    np.testing.assert_array_equal(walk(False), walk(True))


def test_max_out_degree_is_the_largest_row():
    rng = np.random.default_rng(0)
    for n in (1, 2, 17, 500):
        degree = rng.integers(0, 9, n)
        offsets = np.r_[0, np.cumsum(degree)].astype(np.int64)
        assert max_out_degree(offsets) == max(int(degree.max()), 1)
    assert max_out_degree(np.zeros(1, np.int64)) == 1      # no sprites
    assert max_out_degree(np.zeros(4, np.int64)) == 1      # no edges


def test_no_trajectory_kernel_lets_llvm_round_as_it_likes():
    """Serial and parallel stepping are bit-identical by design, not by luck of
    one processor: LLVM optimises each inlined copy of a kernel on its own, and
    with ``fastmath`` (reassociation, fused multiply-adds, approximate functions)
    two copies of one loop may round differently. On a 2-core AMD EPYC the
    serial and parallel flocking goals once differed by 9.5e-7 that way."""
    import inspect

    from numba.core.registry import CPUDispatcher

    from vsprite.sim import _choice, _drivers, _flocking, _grid, _step

    kernels = [(module.__name__, name, obj)
               for module in (_choice, _drivers, _flocking, _grid, _step)
               for name, obj in inspect.getmembers(module, lambda o: isinstance(o, CPUDispatcher))
               if obj.__module__ == module.__name__]
    assert len(kernels) >= 10
    loose = [f"{mod}.{name}: fastmath={obj.targetoptions['fastmath']}"
             for mod, name, obj in kernels if obj.targetoptions.get("fastmath")]
    assert not loose, loose
