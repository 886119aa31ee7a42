"""One creature steered by the keyboard.

    python demos/keyboard.py [--bundle HAMSTER.vsb]

Arrows or WASD give the 8 compass directions; no key lets it play freely. Esc quits.
"""

import argparse

import vsprite

COMPASS = {(1, 0): "E", (1, 1): "NE", (0, 1): "N", (-1, 1): "NW", (-1, 0): "W",
           (-1, -1): "SW", (0, -1): "S", (1, -1): "SE"}


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bundle", help="a .vsb bundle (default: the fish that ships with vsprite)")
    parser.add_argument("--frames", type=int, help="quit after this many frames")
    args = parser.parse_args()

    bundle = vsprite.load_bundle(args.bundle)
    world = vsprite.World(bundle, seed=1)
    world.add(1, controller="keyboard")

    with vsprite.Window(title="vsprite: keyboard") as window:
        renderer = vsprite.Renderer(window.ctx, bundle, size=None,
                                   background=vsprite.background_for(bundle))
        window.on_key(lambda key, action, mods: key == "escape" and window.request_close())

        def frame(dt):
            size = window.framebuffer_size
            goal = world.set_keys(window.pressed_keys)      # None: free play
            heading = "free" if goal is None else COMPASS[tuple(int(round(g)) for g in goal / abs(goal).max())]
            alpha = world.advance(dt)
            renderer.render(vsprite.camera_for(world, size), world.draw_positions(alpha),
                            world.sprite, scale=world.scale, target=window.framebuffer,
                            size=size, text=f"{window.fps:.0f} fps   goal {heading}")

        window.run(frame, max_frames=args.frames)


if __name__ == "__main__":
    vsprite.run_script(main)    # a bad bundle or no display: one line, exit 2
