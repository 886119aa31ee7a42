"""A school of hundreds of fish (Reynolds flocking), with a predator or two.

    python demos/flocking.py [--bundle FISH.vsb] [--count 300] [--predators 1]

Each fish steers by separation, alignment and cohesion with its neighbours
(found through a uniform grid); prey flee the predators, which chase them.
Esc quits, Space pauses.
"""

import argparse

import vsprite


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bundle", help="a .vsb bundle (default: the fish that ships with vsprite)")
    parser.add_argument("--count", type=int, default=300, help="fish in the school (default 300)")
    parser.add_argument("--predators", type=int, default=1, help="predators (default 1)")
    parser.add_argument("--frames", type=int, help="quit after this many frames")
    args = parser.parse_args()

    bundle = vsprite.load_bundle(args.bundle)
    world = vsprite.World(bundle, seed=1, temperature=0.2)
    size = vsprite.app.school_scale(world, args.count)      # small fish for a big school
    world.add(args.count, controller="flock", scale=size)
    world.add(args.predators, controller="flock", role="predator", scale=2.5 * size)
    world.set_flocking(vsprite.app.school_settings(world.body_size * size))

    with vsprite.Window(title="vsprite: flocking") as window:
        renderer = vsprite.Renderer(window.ctx, bundle, size=None,
                                   background=vsprite.background_for(bundle))
        paused = [False]

        def on_key(key, action, mods):
            if action == "press" and key == "escape":
                window.request_close()
            elif action == "press" and key == "space":
                paused[0] = not paused[0]

        window.on_key(on_key)

        def frame(dt):
            size = window.framebuffer_size
            alpha = world.advance(0.0 if paused[0] else dt)
            renderer.render(vsprite.camera_for(world, size), world.draw_positions(alpha),
                            world.sprite, scale=world.scale, target=window.framebuffer,
                            size=size, text=f"{window.fps:.0f} fps   {world.n} fish")

        window.run(frame, max_frames=args.frames)


if __name__ == "__main__":
    vsprite.run_script(main)    # a bad bundle or no display: one line, exit 2
