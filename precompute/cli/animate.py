"""`vsprite animate BUNDLE SCENE.toml -o OUT.mp4`: scripted animation of video sprites."""

from __future__ import annotations

import argparse

HELP = "scripted animation: find sprite sequences that satisfy a TOML scene, and render them"

DESCRIPTION = f"""\
{HELP}.

The scene file declares the length and frame rate, the camera, the sprites with
their start positions, and the constraints (location, path, anti-collision,
frame/pose, area, velocity, backward playback), each with a weight and a time
interval. Beam search (or random play) finds a first plan, one sprite at a
time; hill climbing by subsequence replacement then improves all sprites in
turns. The format is documented in demos/scenes/README.md.

examples:
  vsprite animate default demos/scenes/follow_curve.toml -o curve.mp4 --report
  vsprite animate fish.vsb demos/scenes/crossing.toml -o crossing.mp4 --plan plan.json
"""


def register(subparsers):
    from vsprite.cli.option_types import output_fps, picture_size, seed, within
    from vsprite.limits import SEARCH_LIMITS

    p = subparsers.add_parser("animate", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bundle", help="sprite bundle (.vsb), or 'default' for the fish that "
                                  "ships with vsprite")
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="rendered animation: .mp4 (or .mov/.mkv/.webm), .gif, or a folder "
                        "for PNG frames; - streams an MP4 to standard output (default, "
                        "unless --plan or --report is given: ./SCENE.mp4, named after the "
                        "scene file)")
    p.add_argument("--plan", metavar="JSON",
                   help="also write each sprite's chosen sequence and positions")
    p.add_argument("--report", action="store_true",
                   help="print the cost breakdown per constraint and per sprite (on "
                        "stderr with -o -)")
    group = p.add_argument_group("search (override the scene's [search] table)")
    group.add_argument("--seed", type=seed, help="random seed")
    group.add_argument("--beam-width", type=within(SEARCH_LIMITS["beam_width"]), metavar="B",
                       help="beam width")
    group.add_argument("--iterations", type=within(SEARCH_LIMITS["iterations"]), metavar="N",
                       help="hill-climbing replacements tried per sprite (0: beam only)")
    group.add_argument("--time-budget", type=within(SEARCH_LIMITS["time_budget"]), metavar="S",
                       help="seconds of search at most")
    group.add_argument("--method", choices=("beam", "random"),
                       help="initial search: beam search or random play")
    group = p.add_argument_group("output (override the scene's [output] table)")
    group.add_argument("--fps", type=output_fps, help="output frame rate")
    group.add_argument("--size", type=picture_size, metavar="WxH",
                       help="output size in pixels, e.g. 1280x720")
    p.set_defaults(func=run)


def _overrides(args):
    """The [search] values given on the command line (their types checked the limits)."""
    keys = ("seed", "beam_width", "iterations", "time_budget", "method")
    return {key: getattr(args, key) for key in keys if getattr(args, key) is not None}


def run(args):
    import json
    import sys
    from dataclasses import replace
    from pathlib import Path

    from vsprite.bundle import load_bundle
    from vsprite.io import atomic_output, check_inputs_and_outputs, check_output_path
    from vsprite.io import output_kind
    from vsprite.precompute.animate import build_problem, load_scene, plan_scene, render_plan

    from vsprite.cli.stdout import check_output, is_stdout, refuse_stdout, result_line, shown
    from vsprite.cli.conventions import bundle_file, derived_output

    refuse_stdout("--plan", args.plan, "the plan")
    if not (args.output or args.plan or args.report):
        args.output = str(derived_output(args.scene, ".mp4", here=True))
    overrides = _overrides(args)
    bundle_path = bundle_file(args.bundle)
    folder = bool(args.output) and output_kind(args.output) == "png"
    stream = is_stdout(args.output)  # -o -: a fragmented MP4 on standard output
    inputs = {"BUNDLE": bundle_path, "SCENE": args.scene}
    outputs = {"-o": None if stream else args.output, "--plan": args.plan}
    check_inputs_and_outputs(inputs, outputs, folders=("-o",) if folder else ())
    scene = load_scene(args.scene)
    # The images the scene names (a background, masks) are inputs too.
    check_inputs_and_outputs(scene.input_files(), outputs, folders=("-o",) if folder else ())
    if args.fps is not None or args.size is not None:
        scene.output = replace(scene.output, fps=args.fps or scene.output.fps,
                               size=args.size or scene.output.size)
    if args.output:
        check_output({}, args.output, "the video", folder=folder)
    if args.plan:
        check_output_path(args.plan)
    bundle = load_bundle(bundle_path)
    scene.check_steps(float(bundle.fps))  # the plan steps at the footage's rate
    problem = build_problem(scene, bundle)
    scene.check_starts(problem.starts, *_tank(bundle, problem.body))
    progress = None  # tqdm decides: bars on a terminal only
    plan = plan_scene(scene, bundle, progress=progress, problem=problem, **overrides)

    if args.plan:
        with atomic_output(args.plan) as tmp:
            Path(tmp).write_text(json.dumps(plan.to_json(), sort_keys=True) + "\n",
                                 encoding="utf-8")
    if args.report:  # stdout, unless stdout carries the video
        print(format_report(plan), file=sys.stderr if stream else sys.stdout, flush=True)
    if args.output:
        frames = render_plan(plan, args.output, progress=progress)
        result_line(f"wrote {shown(args.output)}: {frames} frames, {len(scene.sprites)} "
                    f"sprite{'s' if len(scene.sprites) != 1 else ''}, cost "
                    f"{plan.stats['cost']:.4g}", args.output)
    return 0


def _tank(bundle, body: float):
    """The tank in the motion plane (u, v), world units: the background plate's
    extent, centred on the origin as the engine's tank; with no plate, a box 100
    body lengths across (the scene itself says where things are)."""
    plate = getattr(bundle, "background", None)
    if plate is not None:
        h, w = plate.shape[:2]
    else:
        w = h = 100.0 * body
    return (-w / 2, -h / 2), (w / 2, h / 2)


def format_report(plan) -> str:
    """The ``--report`` text: search summary, cost per constraint and sprite, collisions."""
    p = plan.problem
    s = plan.stats
    b = plan.breakdown()
    lines = [
        f"plan: {p.n_sprites} sprite{'s' if p.n_sprites != 1 else ''} x {p.n} steps at "
        f"{p.fps:g} fps ({p.n / p.fps:.2f} s); body length {p.body:.4g} world units; "
        f"cost unit {p.unit:.4g}",
    ]
    search = p.scene.search
    first = (f"beam search (width {search.beam_width})" if s["method"] == "beam"
             else f"random play ({search.samples} samples)")
    line = f"search: {first} {s['initial_seconds']:.2f} s, cost {s['initial_cost']:.6g}"
    if "attempts" in s:
        line += (f"; hill climbing {s['attempts']} tries, {s['accepted']} kept, "
                 f"{s['hill_seconds']:.2f} s, stopped at {s['stopped']}")
    lines.append(line + f"; final cost {s['cost']:.6g}")
    ids = p.ids
    width = max(12, *(len(x) + 2 for x in ids))
    labels = ["smoothness"] + list(b["terms"])
    name_w = max(16, *(len(x) + 2 for x in labels))
    lines.append("cost".ljust(name_w) + "".join(x.rjust(width) for x in ids)
                 + "total".rjust(width))
    for label in labels:
        row = []
        total = 0.0
        for sp in b["sprites"]:
            value = sp["smoothness"] if label == "smoothness" else sp["terms"].get(label)
            row.append("-".rjust(width) if value is None else f"{value:.4g}".rjust(width))
            total += value or 0.0
        lines.append(f"  {label}".ljust(name_w) + "".join(row) + f"{total:.4g}".rjust(width))
    lines.append("  total".ljust(name_w) + "".join(f"{sp['total']:.4g}".rjust(width)
                                                  for sp in b["sprites"])
                 + f"{b['total']:.4g}".rjust(width))
    lines.append("jumps".ljust(name_w) + "".join(str(sp["jumps"]).rjust(width)
                                                for sp in b["sprites"]))
    if p.graph.has_backward:
        lines.append("backward frames".ljust(name_w) + "".join(
            str(sp["backward_frames"]).rjust(width) for sp in b["sprites"]))
    for label, count in b["collisions"].items():
        lines.append(f"collisions ({label}): {count} frame{'s' if count != 1 else ''} "
                     f"closer than the minimum distance")
    return "\n".join(lines)
