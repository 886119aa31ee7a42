"""Extraction benchmarks: throughput (decoding included) and peak memory.

Throughput: synthetic fish-tank footage at each ``--sizes`` entry (default
640x480 and 1280x720), ``--frames`` frames, encoded as mp4; the time of
``extract_sprites`` from file to sprites (decoding, both passes, tiles). The goal
is 3x real time for 30 fps footage, i.e. 90 frames per second. Decoding alone is
timed on the same file as a baseline, and the ratio printed.

Memory: a ``--short-minutes`` clip and a ``--long-minutes`` clip (the short one's
packets repeated, so no re-encoding) at ``--memory-size``; each is extracted in a
fresh process that reports its peak resident memory. The two peaks should be
close once the memory of the kept sprites (which grows with the clip) is taken
off.

Examples::

    python bench/bench_extract.py                      # full run (several minutes)
    python bench/bench_extract.py --frames 60 --sizes 320x240 --short-minutes 0.1 \\
        --long-minutes 0.5                              # a quick check
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _size(text):
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def make_clip(path, frames, size, seed=1, fish=1):
    from assets.synth import write_fishtank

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


def decode_fps(path):
    from precompute.footage import open_footage

    clip = open_footage(path)
    t = time.perf_counter()
    n = sum(1 for _ in clip.frames(prefetch=4))
    return n / (time.perf_counter() - t)


def throughput(size, frames, workdir):
    from precompute.extract import extract_sprites

    path = make_clip(Path(workdir) / f"tank_{size[0]}x{size[1]}.mp4", frames, size)
    extract_sprites(path, end=min(frames, 40))  # compile / warm the numba kernels
    base = decode_fps(path)
    t = time.perf_counter()
    sprites = extract_sprites(path)
    elapsed = time.perf_counter() - t
    fps = frames / elapsed
    st = sprites.stats
    return dict(size=f"{size[0]}x{size[1]}", frames=frames, seconds=round(elapsed, 3),
                fps=round(fps, 1), realtime_30fps=round(fps / 30.0, 2),
                calibration_seconds=round(st.calibration_seconds, 3),
                per_frame_pass_fps=round(frames / st.extraction_seconds, 1),
                goal_fps=90, meets_goal=fps >= 90, decode_only_fps=round(base, 1),
                extract_vs_decode=round(fps / base, 3), sprites=len(sprites))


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

    from precompute.extract import extract_sprites
    from precompute.extract import _kernels  # noqa: F401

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
    out = {}
    # Compile (or load) the numba kernels once, so no child measures the JIT.
    subprocess.run([sys.executable, __file__, "--child-extract", str(short)],
                   capture_output=True, text=True, check=True, cwd=ROOT)
    for name, path in (("short", short), ("long", long)):
        r = subprocess.run([sys.executable, __file__, "--child-extract", str(path)],
                           capture_output=True, text=True, check=True, cwd=ROOT)
        out[name] = json.loads(r.stdout.strip().splitlines()[-1])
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="640x480,1280x720",
                   help="comma-separated frame sizes for throughput (default 640x480,1280x720)")
    p.add_argument("--frames", type=int, default=300, help="frames per throughput clip")
    p.add_argument("--memory-size", type=_size, default=(320, 240),
                   help="frame size of the memory clips (default 320x240)")
    p.add_argument("--short-minutes", type=float, default=1.0)
    p.add_argument("--long-minutes", type=float, default=10.0)
    p.add_argument("--skip-memory", action="store_true")
    p.add_argument("--skip-throughput", action="store_true")
    p.add_argument("--child-extract", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child_extract:
        child_extract(args.child_extract)
        return 0
    print(f"bench_extract: {os.cpu_count()} CPUs (timings are noisy when the machine is shared)")
    with tempfile.TemporaryDirectory(prefix="bench_extract_") as work:
        if not args.skip_throughput:
            for text in args.sizes.split(","):
                r = throughput(_size(text), args.frames, work)
                print(f"throughput {r['size']}: {r['fps']} fps ({r['realtime_30fps']}x real "
                      f"time at 30 fps; goal 90 fps: {'met' if r['meets_goal'] else 'NOT met'}); "
                      f"calibration {r['calibration_seconds']} s, per-frame pass "
                      f"{r['per_frame_pass_fps']} fps; decoding alone {r['decode_only_fps']} "
                      f"fps, extraction/decoding {r['extract_vs_decode']}")
                print("  " + json.dumps(r))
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
