"""`vsprite synth SCENE -o OUT`: synthetic footage with a ground-truth file beside it."""

from __future__ import annotations

HELP = "generate synthetic footage with ground truth (e.g. `vsprite synth fishtank -o tank.mp4`)"


def register(subparsers):
    from vsprite.assets.synth import SCENES

    p = subparsers.add_parser("synth", help=HELP, description=HELP)
    scenes = p.add_subparsers(title="scenes", metavar="SCENE", dest="scene")
    for name in sorted(SCENES):
        scene = SCENES[name]
        sp = scenes.add_parser(name, help=scene.help, description=scene.help)
        sp.add_argument("-o", "--output", default=None,
                        help=f"output video (.mp4, .gif, or a folder name for PNGs); the "
                             f"ground truth goes beside it as NAME.truth.npz (default: "
                             f"./{name}.mp4)")
        scene.add_arguments(sp)
        sp.set_defaults(func=run)
    p.set_defaults(func=_no_scene, synth_parser=p)


def _no_scene(args):
    args.synth_parser.print_help()
    return 2


def run(args):
    from vsprite.assets.synth import SCENES
    from vsprite.assets.synth import truth_path_for
    from vsprite.io import check_inputs_and_outputs, check_output_path
    from vsprite.cli.conventions import derived_output, result
    from vsprite.io import output_kind
    from vsprite.cli.stdout import refuse_stdout

    refuse_stdout("-o", args.output, "synthetic footage (its ground truth is written beside "
                  "the video, named after it)")
    if args.output is None:
        args.output = str(derived_output(args.scene, ".mp4", here=True))
    folder = output_kind(args.output) == "png"
    check_inputs_and_outputs({}, {"-o": args.output, "ground truth": truth_path_for(args.output)},
                             folders=("-o",) if folder else ())
    check_output_path(args.output, directory=folder)  # a folder of the user's is refused
    video, truth = SCENES[args.scene].run(args)
    result(f"wrote {video} and {truth}")
    return 0
