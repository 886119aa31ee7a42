"""Extraction benchmarks: throughput (decoding included) and peak memory.

Throughput: synthetic fish-tank footage at each ``--sizes`` entry (default
640x480 and 1280x720), ``--frames`` frames, encoded as mp4 by ``vsprite.assets.synth``;
the time of ``extract_sprites`` from file to sprites (decoding, both passes,
tiles). The goal is 3x real time for 30 fps footage, i.e. 90 frames per second.
Each timing runs in a fresh process (numba kernels loaded from the cache and
warmed on a short run first), ``--repeat`` times; the best and the median are
printed, with the CPU time of the process (all threads) and how many cores other
processes used meanwhile (read from ``/proc/stat``: timings with ``others`` well
above 0 were taken on a shared machine).

Shadows: the current code runs twice per size, alternating run by run: with
the cast-shadow test (``shadows="remove"``, the default) and without it
(``shadows="keep"``, the mask of before the shadow test; the codec noise floor
and hysteresis stay on), and the ratio is printed.

``--baseline DIR`` times another checkout of the project (for example ``git
archive HEAD | tar -x -C /tmp/base``) on the same clips, alternating run by run
with this one, and prints the ratio of the two.

Reference points on the same file: decoding alone (every frame to RGB, the
threads the per-frame pass uses), and decoding only the reference frames (what
the calibration pass must decode when keyframes are rare), both as frames per
second of the clip.

Memory: a ``--short-minutes`` clip and a ``--long-minutes`` clip (the short one's
packets repeated, so no re-encoding) at ``--memory-size``; each is extracted in a
fresh process that reports its peak resident memory. The two peaks should be
close once the memory of the kept sprites (which grows with the clip) is taken
off.

Examples::

    python bench/bench_extract.py                      # full run (several minutes)
    python bench/bench_extract.py --frames 60 --sizes 320x240 --repeat 1 \\
        --short-minutes 0.1 --long-minutes 0.5          # a quick check
    python bench/bench_extract.py --sizes 1280x720 --skip-memory --repeat 7 \\
        --baseline /tmp/base                            # before/after at 720p
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_FPS = 90.0


def _size(text):
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def make_clip(path, frames, size, seed=1, fish=1):
    from vsprite.assets.synth import write_fishtank

    write_fishtank(path, frames=frames, seed=seed, fish=fish, size=size)
    return Path(path)


def repeat_clip(src, dst, times):
    """Concatenate ``times`` copies of ``src``'s packets into ``dst`` (no re-encoding)."""
    import av

    with av.open(str(src)) as inp, av.open(str(dst), "w") as out:
        in_stream = inp.streams.video[0]
        out_stream = out.add_stream_from_template(in_stream)
        packets = [p for p in inp.demux(in_stream) if p.size]
        first = min(p.pts for p in packets)
        span = max(p.pts for p in packets) - first + (packets[1].pts - packets[0].pts
                                                      if len(packets) > 1 else 1)
        span = max(span, 1)
        for k in range(times):
            for p in packets:
                q = av.Packet(bytes(p))
                q.pts = p.pts + k * span
                q.dts = p.dts + k * span if p.dts is not None else None
                q.time_base = p.time_base
                q.is_keyframe = p.is_keyframe
                q.stream = out_stream
                out.mux(q)
    return Path(dst)


def _cpu_ticks():
    """(total, idle) jiffies of the whole machine, or None without /proc."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return sum(v), v[3] + v[4]
    except OSError:
        return None


def _others(before, after, cpu_seconds, wall) -> float | None:
    """Cores that other processes kept busy between two ``_cpu_ticks``."""
    if before is None or after is None or after[0] == before[0]:
        return None
    busy = 1.0 - (after[1] - before[1]) / (after[0] - before[0])
    return round(busy * (os.cpu_count() or 1) - cpu_seconds / wall, 2)


def child_throughput(path, shadows=None):
    """In a fresh process (sys.path set by the parent): warm up, then time one run."""
    import vsprite.precompute
    from vsprite.precompute.extract import extract_sprites

    options = {} if shadows is None else dict(shadows=shadows)
    extract_sprites(path, end=40, **options)  # load the numba kernels, warm the caches
    ticks = _cpu_ticks()
    t, c = time.perf_counter(), time.process_time()
    sprites = extract_sprites(path, **options)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    st = sprites.stats
    print(json.dumps(dict(wall=wall, cpu=cpu, others=_others(ticks, _cpu_ticks(), cpu, wall),
                          frames=st.frames_read, sprites=len(sprites),
                          calibration=st.calibration_seconds, extraction=st.extraction_seconds,
                          code=str(Path(vsprite.precompute.__file__).parent.parent))))


def child_decode(path):
    """Decoding alone, as the extraction decodes: every frame to RGB (the pass's
    threads), and the reference frames only (the calibration's worst case)."""
    import av

    from vsprite.precompute.footage import open_footage
    from vsprite.precompute.footage._open import _use_threads

    clip = open_footage(path)
    ticks = _cpu_ticks()
    t, c = time.perf_counter(), time.process_time()
    n = sum(1 for _ in clip.frames(prefetch=8))
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    out = dict(frames=n, all_wall=wall, all_cpu=cpu, all_others=_others(ticks, _cpu_ticks(),
                                                                         cpu, wall))
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        _use_threads(stream, "AUTO", extra=0)
        stream.codec_context.skip_frame = "NONREF"
        t, c = time.perf_counter(), time.process_time()
        refs = sum(1 for _ in container.decode(stream))
        out.update(refs=refs, refs_wall=time.perf_counter() - t, refs_cpu=time.process_time() - c)
    print(json.dumps(out))


def _run_child(root, *args):
    env = dict(os.environ, PYTHONPATH=str(root))
    r = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True,
                       cwd=root, env=env)
    if r.returncode:
        raise RuntimeError(f"child {args} in {root} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _summary(runs, frames):
    walls = sorted(r["wall"] for r in runs)
    best = min(runs, key=lambda r: r["wall"])
    return dict(code=best["code"],
        best_fps=round(frames / walls[0], 1),
        median_fps=round(frames / statistics.median(walls), 1),
        best_seconds=round(walls[0], 3), cpu_seconds_median=round(statistics.median(
            r["cpu"] for r in runs), 3), cpu_seconds_best_run=round(best["cpu"], 3),
        calibration_seconds_best_run=round(best["calibration"], 3),
        per_frame_pass_fps_best_run=round(frames / best["extraction"], 1),
        others_best_run=best["others"], others_max=max((r["others"] or 0.0) for r in runs),
        runs=len(runs))


def throughput(size, frames, workdir, repeat, baseline=None):
    path = make_clip(Path(workdir) / f"tank_{size[0]}x{size[1]}.mp4", frames, size)
    roots = [("current", ROOT, "remove"), ("shadows_keep", ROOT, "keep")] + \
        ([("baseline", Path(baseline), None)] if baseline else [])
    runs = {name: [] for name, _, _ in roots}
    for _ in range(repeat):
        for name, root, shadows in roots:  # alternate, so all see the same conditions
            extra = ("--child-shadows", shadows) if shadows else ()
            runs[name].append(_run_child(root, "--child-throughput", str(path), *extra))
    decode = _run_child(ROOT, "--child-decode", str(path))
    out = dict(size=f"{size[0]}x{size[1]}", frames=frames, goal_fps=GOAL_FPS)
    for name, _, _ in roots:
        out[name] = _summary(runs[name], frames)
    cur = out["current"]
    cur["meets_goal"] = cur["best_fps"] >= GOAL_FPS
    cur["realtime_30fps_best"] = round(cur["best_fps"] / 30.0, 2)
    keep = out["shadows_keep"]
    out["shadow_test_cost_best"] = round(keep["best_fps"] / cur["best_fps"], 3)
    out["shadow_test_cost_median"] = round(keep["median_fps"] / cur["median_fps"], 3)
    if baseline:
        base = out["baseline"]
        out["speedup_best"] = round(cur["best_fps"] / base["best_fps"], 2)
        out["speedup_median"] = round(cur["median_fps"] / base["median_fps"], 2)
        out["cpu_ratio_median"] = round(cur["cpu_seconds_median"] / base["cpu_seconds_median"], 2)
    out["decode_all_fps"] = round(decode["frames"] / decode["all_wall"], 1)
    out["decode_all_cpu_seconds"] = round(decode["all_cpu"], 3)
    out["decode_all_others"] = decode["all_others"]
    out["decode_reference_frames"] = decode["refs"]
    out["decode_reference_seconds"] = round(decode["refs_wall"], 3)
    out["decode_reference_cpu_seconds"] = round(decode["refs_cpu"], 3)
    out["extract_vs_decode_all"] = round(cur["best_fps"] / out["decode_all_fps"], 3)
    return out


def peak_rss_bytes() -> int:
    """This process's peak resident memory.

    ``VmHWM`` belongs to the process image, whereas ``ru_maxrss`` survives
    ``exec`` and so can report the parent's peak; use it only where there is no
    ``/proc``.
    """
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def child_extract(path):
    """Run in a fresh process: extract, then report peak RSS and kept bytes."""
    import numpy as np  # noqa: F401  (imports count as the baseline)

    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.extract import _kernels  # noqa: F401

    base = peak_rss_bytes()
    t = time.perf_counter()
    sprites = extract_sprites(path)
    elapsed = time.perf_counter() - t
    peak = peak_rss_bytes()
    kept = sum(a.nbytes for a in sprites.arrays().values())
    print(json.dumps(dict(peak=peak, baseline=base, kept=kept, sprites=len(sprites),
                          frames=sprites.meta["frames_read"], seconds=elapsed)))


def memory(size, short_minutes, long_minutes, workdir, fps=30):
    short_frames = max(30, int(round(short_minutes * 60 * fps)))
    short = make_clip(Path(workdir) / "short.mp4", short_frames, size, seed=3)
    times = max(1, int(round(long_minutes / short_minutes)))
    long = repeat_clip(short, Path(workdir) / "long.mp4", times)
    # Compile (or load) the numba kernels once, so no child measures the JIT.
    _run_child(ROOT, "--child-extract", str(short))
    out = {name: _run_child(ROOT, "--child-extract", str(path))
           for name, path in (("short", short), ("long", long))}
    mb = 1 / 2 ** 20
    s, lg = out["short"], out["long"]
    return dict(
        size=f"{size[0]}x{size[1]}", short_frames=s["frames"], long_frames=lg["frames"],
        short_peak_mb=round(s["peak"] * mb, 1), long_peak_mb=round(lg["peak"] * mb, 1),
        long_over_short=round(lg["peak"] / s["peak"], 3),
        short_kept_mb=round(s["kept"] * mb, 1), long_kept_mb=round(lg["kept"] * mb, 1),
        short_peak_minus_kept_mb=round((s["peak"] - s["kept"]) * mb, 1),
        long_peak_minus_kept_mb=round((lg["peak"] - lg["kept"]) * mb, 1),
        minus_kept_ratio=round((lg["peak"] - lg["kept"]) / (s["peak"] - s["kept"]), 3),
        baseline_mb=round(s["baseline"] * mb, 1),
        long_fps=round(lg["frames"] / lg["seconds"], 1))


def _print_throughput(r):
    cur = r["current"]
    print(f"throughput {r['size']}, {r['frames']} frames: best {cur['best_fps']} fps, median "
          f"{cur['median_fps']} fps of {cur['runs']} ({cur['realtime_30fps_best']}x real time "
          f"at 30 fps; goal {GOAL_FPS:g} fps: {'met' if cur['meets_goal'] else 'NOT met'}); "
          f"CPU {cur['cpu_seconds_median']} s (median); best run: calibration "
          f"{cur['calibration_seconds_best_run']} s, per-frame pass "
          f"{cur['per_frame_pass_fps_best_run']} fps, other processes "
          f"{cur['others_best_run']} cores")
    keep = r["shadows_keep"]
    print(f"  shadows keep (no shadow test): best {keep['best_fps']} fps, median "
          f"{keep['median_fps']} fps; shadows remove takes {r['shadow_test_cost_best']}x the "
          f"time (best), {r['shadow_test_cost_median']}x (median)")
    if "baseline" in r:
        base = r["baseline"]
        print(f"  baseline: best {base['best_fps']} fps, median {base['median_fps']} fps, CPU "
              f"{base['cpu_seconds_median']} s; speedup {r['speedup_best']}x (best), "
              f"{r['speedup_median']}x (median); CPU ratio {r['cpu_ratio_median']}")
    print(f"  decoding alone: {r['decode_all_fps']} fps (CPU {r['decode_all_cpu_seconds']} s); "
          f"reference frames only ({r['decode_reference_frames']} frames, the calibration's "
          f"decode): {r['decode_reference_seconds']} s; extraction/decoding "
          f"{r['extract_vs_decode_all']}")
    print("  " + json.dumps(r))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="640x480,1280x720",
                   help="comma-separated frame sizes for throughput (default 640x480,1280x720)")
    p.add_argument("--frames", type=int, default=300, help="frames per throughput clip")
    p.add_argument("--repeat", type=int, default=5, help="timed runs per size (default 5)")
    p.add_argument("--baseline", metavar="DIR",
                   help="another checkout of the project to time on the same clips")
    p.add_argument("--memory-size", type=_size, default=(320, 240),
                   help="frame size of the memory clips (default 320x240)")
    p.add_argument("--short-minutes", type=float, default=1.0)
    p.add_argument("--long-minutes", type=float, default=10.0)
    p.add_argument("--skip-memory", action="store_true")
    p.add_argument("--skip-throughput", action="store_true")
    p.add_argument("--child-extract", help=argparse.SUPPRESS)
    p.add_argument("--child-throughput", help=argparse.SUPPRESS)
    p.add_argument("--child-shadows", help=argparse.SUPPRESS)
    p.add_argument("--child-decode", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child_extract:
        child_extract(args.child_extract)
        return 0
    if args.child_throughput:
        child_throughput(args.child_throughput, args.child_shadows)
        return 0
    if args.child_decode:
        child_decode(args.child_decode)
        return 0
    sys.path.insert(0, str(ROOT))
    print(f"bench_extract: {os.cpu_count()} CPUs (timings are noisy when the machine is shared)")
    with tempfile.TemporaryDirectory(prefix="bench_extract_") as work:
        if not args.skip_throughput:
            for text in args.sizes.split(","):
                _print_throughput(throughput(_size(text), args.frames, work, max(1, args.repeat),
                                             args.baseline))
        if not args.skip_memory:
            r = memory(args.memory_size, args.short_minutes, args.long_minutes, work)
            print(f"memory {r['size']}: peak {r['short_peak_mb']} MB for {r['short_frames']} "
                  f"frames, {r['long_peak_mb']} MB for {r['long_frames']} frames "
                  f"(ratio {r['long_over_short']}); minus kept sprites "
                  f"{r['short_peak_minus_kept_mb']} MB vs {r['long_peak_minus_kept_mb']} MB "
                  f"(ratio {r['minus_kept_ratio']})")
            print("  " + json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
