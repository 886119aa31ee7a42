"""`vsprite play`: the creature in a window, steered by mouse, keyboard or flocking."""

from __future__ import annotations

import sys

HELP = "play a bundle in a window: a fish that follows the mouse, keyboard or flocking"
DESCRIPTION = """\
Play a sprite bundle in a window. With no bundle, plays the fish that ships with
vsprite, following the mouse pointer.

keys: Esc quits, Space pauses, F12 saves a screenshot, C cycles the controller
(mouse -> keyboard -> flock). Keyboard control: arrows or WASD, none = free play.

On a machine with no display, renders a short headless clip of the same demo
instead and says where it wrote it.

Screenshots and that clip go to the current folder, or to $VSPRITE_OUTPUT_DIR
if it is set; each is printed with its full path.
"""


def register(subparsers):
    import argparse

    from ._options import add_scene_options
    from .option_types import frame_count, seconds

    p = subparsers.add_parser("play", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scene_options(p, default_control="mouse",
                      play_note="; shrunk to fit the screen")
    p.add_argument("--frames", type=frame_count, default=None,
                   help="stop after this many frames (default: run until closed)")
    p.add_argument("--hud", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the fps / sprites / controller readout (default: on; "
                        "--no-hud hides it)")
    p.add_argument("--fallback-output", default=None, metavar="PATH",
                   help="where the headless clip goes when there is no display "
                        "(default: vsprite-play.mp4 in $VSPRITE_OUTPUT_DIR or the "
                        "current folder)")
    p.add_argument("--fallback-seconds", type=seconds, default=10.0, metavar="S",
                   help="length of that clip (default: 10)")
    p.set_defaults(func=run)


def run(args):
    from ..app import NoDisplayError, Window
    from ..app import build_while_drawing
    from ..io import check_inputs_and_outputs
    from ..io import output_kind
    from .conventions import output_dir, result
    from ._options import bundle_inputs, load_bundles, make_player, render_clip
    from .stdout import refuse_stdout

    refuse_stdout("--fallback-output", args.fallback_output, "the clip of a machine without "
                  "a display (vsprite render -o - streams one)")
    if args.fallback_output is None:
        args.fallback_output = str(output_dir() / "vsprite-play.mp4")
    folder = output_kind(args.fallback_output) == "png"
    check_inputs_and_outputs(bundle_inputs(args),
                             {"--fallback-output": args.fallback_output},
                             folders=("--fallback-output",) if folder else ())

    # The bundle is read (and a bad one refused) before any window opens.
    bundles = load_bundles(args)
    bundle = bundles if len(bundles) > 1 else bundles[0]
    if args.size is None:
        args.size = window_picture(bundles[0])
    try:
        window = Window(size=args.size,
                        title="vsprite: " + " + ".join(b.path.name for b in bundles))
    except NoDisplayError as exc:
        player = make_player(args, bundle)
        player.hud = args.hud
        frames = args.frames or max(1, round(args.fallback_seconds * player.bundle.fps))
        print(f"vsprite: {exc}; rendering a {frames / player.bundle.fps:.0f} s headless clip "
              f"of the {args.control} demo instead", file=sys.stderr)
        path = render_clip(player, args.fallback_output, frames)
        result(f"wrote {path} ({frames} frames, {args.size[0]}x{args.size[1]})")
        return 0
    with window:
        # A first run compiles the simulation kernels (10-40 s): the window is open
        # and drawn meanwhile, the world is made and stepped once on a thread.
        player = build_while_drawing(window, bundles[0], lambda: make_player(args, bundle),
                                     warm=_warm_up)
        if player is None:  # closed while starting
            return 0
        player.hud = args.hud
        player.resize(window.framebuffer_size)
        player.run_window(window, max_frames=args.frames, screenshot_dir=output_dir())
    return 0


#: Share of the screen's work area a window may take: room for its title bar and
#: borders, which the work area does not count.
_SCREEN_SHARE = 0.9
#: The long side of the picture when no screen can be measured (no display: the
#: headless clip), so that footage of a big camera does not make a huge clip.
_UNKNOWN_SCREEN_SIDE = 1280


def window_picture(bundle) -> tuple[int, int]:
    """The window ``play`` opens with no ``--size``: the bundle's footage picture
    (:func:`~vsprite.cli._options.footage_picture`) shrunk, keeping its aspect, to
    fit the screen (never enlarged: the window can be resized)."""
    from ._options import even_picture, footage_picture

    screen = _screen_size()
    if screen is None:
        box = (_UNKNOWN_SCREEN_SIDE, _UNKNOWN_SCREEN_SIDE)
    else:
        box = (_SCREEN_SHARE * screen[0], _SCREEN_SHARE * screen[1])
    return even_picture(footage_picture(bundle), box)


def _screen_size():
    """The primary monitor's work area (its video mode if the work area is unknown),
    in the units a window's size is given in; None with no display or no monitor."""
    from ..app import display_available

    if not display_available():
        return None
    try:
        import glfw

        # Quiet: a display that cannot be used is reported once, by the Window.
        glfw.set_error_callback(lambda code, text: None)
        if not glfw.init():
            return None
        try:
            monitor = glfw.get_primary_monitor()
            if not monitor:
                return None
            _x, _y, width, height = glfw.get_monitor_workarea(monitor)
            if width <= 0 or height <= 0:
                mode = glfw.get_video_mode(monitor)
                width, height = mode.size.width, mode.size.height
        finally:
            glfw.terminate()  # no window is open yet; Window starts glfw again
    except Exception:  # a glfw without monitors or a broken display: no screen known
        return None
    return (width, height) if width > 0 and height > 0 else None


def _warm_up(player) -> None:
    """One simulation step on a copy of the player's world, so that the step kernels
    are compiled before the window needs them; the player's own world is not
    touched, so the run is the same as without the warm-up."""
    import copy

    world = player.world
    shared = {id(b): b for b in world.bundles}  # the bundles' tiles are not copied
    scratch = copy.deepcopy(world, memo=shared)
    scratch.advance(1.0 / float(world.bundle.fps))
