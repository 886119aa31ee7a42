"""A fish that follows the mouse pointer around the tank.

    python demos/mouse_fish.py [--bundle FISH.vsb]

Move the pointer: the fish turns and swims to it, then idles near it. Esc quits.
"""

import argparse

import vsprite


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bundle", help="a .vsb bundle (default: the fish that ships with vsprite)")
    parser.add_argument("--frames", type=int, help="quit after this many frames")
    args = parser.parse_args()

    bundle = vsprite.load_bundle(args.bundle)
    world = vsprite.World(bundle, seed=1)
    fish = world.add(1, controller="mouse")

    with vsprite.Window(title="vsprite: mouse fish") as window:
        renderer = vsprite.Renderer(window.ctx, bundle, size=None,
                                   background=vsprite.background_for(bundle))
        window.on_key(lambda key, action, mods: key == "escape" and window.request_close())

        def frame(dt):
            size = window.framebuffer_size
            camera = vsprite.camera_for(world, size)
            # The pointer, on the plane the fish swims in.
            depth = float(world.position[fish[0], 2])
            world.set_pointer(camera.unproject_to_plane(*window.pointer, plane_z=depth))
            alpha = world.advance(dt)              # fixed steps at the footage's rate
            renderer.render(camera, world.draw_positions(alpha), world.sprite,
                            scale=world.scale, target=window.framebuffer, size=size)

        window.run(frame, max_frames=args.frames)


if __name__ == "__main__":
    vsprite.run_script(main)    # a bad bundle or no display: one line, exit 2
