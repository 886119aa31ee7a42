"""Fuzz the loaders: thousands of mutated ``.vsb``, ``.sprites`` and ``.vtx`` files.

Each mutant is loaded in a worker subprocess and, when it loads, used as a
program would: a bundle is stepped (World of 50 sprites, 300 steps) and rendered
(headless EGL), a ``.sprites`` file is built into a bundle that is stepped and
rendered, a ``.vtx`` is played in every mode and drawn; ``vsprite inspect``'s
code runs on every mutant (see ``tests/engine/bundle/fuzz_kit.py``). Then the
real command line, ``python -m vsprite.precompute inspect`` (and ``build`` on
``.sprites`` mutants), runs on a sample, which must exit 0 or print one line
without a traceback.

Prints counts by outcome and by mutation kind, the first few bad outcomes, and
exits 1 if there was any.

    python bench/fuzz_files.py                        # 3,000 mutants, seed 0
    python bench/fuzz_files.py --count 6000 --seed 7 --workers 2
    python bench/fuzz_files.py --cli-sample 0         # skip the command-line sample
"""

from __future__ import annotations

import argparse
import collections
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "engine" / "bundle"))


def cli_check(command: str, path: Path, out_folder: Path) -> str | None:
    """Run ``python -m vsprite.precompute COMMAND path``; the problem as a string, or None."""
    args = [sys.executable, "-m", "vsprite.precompute", command, str(path)]
    if command == "build":
        args += ["-o", str(out_folder / (path.stem + ".vsb"))]
    proc = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=300)
    err = proc.stderr.strip()
    if "Traceback" in err:
        return f"{command} {path.name}: traceback: {err[-600:]}"
    if proc.returncode < 0:
        return f"{command} {path.name}: killed by signal {-proc.returncode}"
    if proc.returncode != 0 and len(err.splitlines()) != 1:
        return f"{command} {path.name}: exit {proc.returncode} with {len(err.splitlines())} " \
               f"lines: {err[-600:]}"
    return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=3000,
                        help="mutants in all, split evenly over the three kinds (default 3000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="worker subprocesses (default 2)")
    parser.add_argument("--cli-sample", type=int, default=60,
                        help="mutants also run through `vsprite inspect` (and `build` for "
                             ".sprites) as real commands (default 60)")
    parser.add_argument("--plots", action="store_true",
                        help="also draw `inspect --plots` of every bundle and texture mutant "
                             "(slower)")
    parser.add_argument("--keep", metavar="DIR", help="write the mutants here and keep them")
    args = parser.parse_args(argv)

    import numpy as np

    import fuzz_kit as fk

    with tempfile.TemporaryDirectory(prefix="vsprite-fuzz-") as tmp:
        folder = Path(args.keep) if args.keep else Path(tmp)
        t0 = time.perf_counter()
        seeds = fk.make_seed_files(folder / "seeds")
        per_kind = max(1, args.count // len(fk.KINDS))
        jobs = list(fk.mutants(seeds, folder / "mutants", per_kind, args.seed))
        t1 = time.perf_counter()
        by_outcome = collections.Counter()
        by_kind = collections.Counter()
        by_mutation = collections.defaultdict(collections.Counter)
        late = []
        bad = []
        with fk.WorkerPool(args.workers, plots=args.plots) as pool:
            for (kind, mutation, path), result in pool.run(jobs):
                outcome = result["outcome"]
                by_outcome[outcome] += 1
                by_kind[kind, outcome] += 1
                by_mutation[mutation][outcome] += 1
                if result.get("late"):
                    late.append((path, result))
                if outcome not in fk.GOOD_OUTCOMES:
                    bad.append((path, result))
        t2 = time.perf_counter()

        # The real command line on a sample: one line or a summary, never a traceback.
        rng = np.random.default_rng(args.seed)
        sample = [jobs[i] for i in rng.choice(len(jobs), min(args.cli_sample, len(jobs)),
                                              replace=False)] if args.cli_sample else []
        calls = [("inspect", path) for _, _, path in sample]
        calls += [("build", path) for kind, _, path in sample if kind == "sprites"]
        out = folder / "cli-out"
        out.mkdir(exist_ok=True)
        with ThreadPoolExecutor(args.workers) as ex:
            cli_problems = [p for p in ex.map(lambda c: cli_check(c[0], c[1], out), calls) if p]
        t3 = time.perf_counter()

    n = len(jobs)
    print(f"{n} mutants ({per_kind} per kind, seed {args.seed}); made in {t1 - t0:.1f} s, "
          f"checked in {t2 - t1:.1f} s ({n / max(t2 - t1, 1e-9):.0f}/s on {args.workers} "
          f"workers)")
    print("outcomes:   " + ", ".join(f"{k} {v}" for k, v in sorted(by_outcome.items()))
          + f" (refused after loading: {len(late)})")
    for kind in fk.KINDS:
        print(f"  {kind:8s}  " + ", ".join(f"{o} {c}" for (k, o), c in sorted(by_kind.items())
                                            if k == kind))
    print("by mutation:")
    for mutation in fk.MUTATIONS:
        counts = by_mutation.get(mutation, {})
        print(f"  {mutation:15s} " + ", ".join(f"{o} {c}" for o, c in sorted(counts.items())))
    print(f"command line: {len(calls)} runs ({sum(c == 'inspect' for c, _ in calls)} inspect, "
          f"{sum(c == 'build' for c, _ in calls)} build) in {t3 - t2:.1f} s, "
          f"{len(cli_problems)} with a traceback or a multi-line error")
    for path, result in bad[:10]:
        print(f"BAD {result['outcome']}: {path.name}: {result.get('detail', '')[-800:]}")
    for path, result in late[:5]:
        print(f"late refusal (the right error, but after loading): {path.name}: "
              f"{result['detail']}")
    for problem in cli_problems[:10]:
        print(f"BAD cli: {problem}")
    return 1 if bad or cli_problems else 0


if __name__ == "__main__":
    sys.exit(main())
