# Writes a small Cycles test scene: a floor, a few objects with different materials, a camera,
# a light and a cube that moves over the frame range. The tests and the benchmark generate their
# .blend files with it, so no binary scene has to live in the repository.
#
#   blender -b --factory-startup -noaudio --python jobs/blender/make_scene.py -- OUT.blend \
#       [--width 64] [--height 48] [--samples 16] [--frames 1-3] [--adaptive] [--denoise]
#       [--no-camera] [--autoexec-marker PATH] [--misbehave crash|hang --marker PATH] [--detail N]
#       [--percentage 100] [--frame-current N] [--cameras N] [--view-layers N]
#       [--first-layer-off] [--format OPEN_EXR|PNG|TIFF] [--color-depth 8|16|32]
#       [--view Filmic] [--look NAME] [--exposure 0] [--gamma 1] [--curve-mapping]
#       [--dither 1] [--transparent] [--output-view VIEW]
#
# The output settings default to 32-bit float EXR; the colour management to Blender's own
# defaults for a new file (view Filmic, no look, dither 1).
# --cameras N adds N - 1 cameras elsewhere and makes the last one the scene's camera.
# --view-layers N adds view layers whose objects wear one flat colour each (a material
# override); --first-layer-off leaves the first layer out of the render.
# --output-view makes the output override the scene's colour management with that view
# (image_settings.color_management OVERRIDE).
#
# --autoexec-marker stores a text block registered to run when the file loads (text.use_module)
# that writes PATH: with autoexec disabled (-Y) the marker must never appear.
# --misbehave stores such a text block too (so it needs the file trusted): it makes Blender kill
# itself, or hang, in its third render (a worker's second bucket) unless PATH exists, which it
# creates first. A restarted Blender then renders normally: the tests' crash and timeout.
# --detail N subdivides the sphere and adds N x N glossy spheres (for a heavier benchmark scene).
import argparse
import sys

import bpy


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="make_scene.py")
    p.add_argument("output")
    p.add_argument("--width", type=int, default=64)
    p.add_argument("--height", type=int, default=48)
    p.add_argument("--samples", type=int, default=16)
    p.add_argument("--frames", default="1-3")
    p.add_argument("--adaptive", action="store_true")
    p.add_argument("--denoise", action="store_true")
    p.add_argument("--no-camera", action="store_true")
    p.add_argument("--autoexec-marker")
    p.add_argument("--misbehave", choices=["crash", "hang"])
    p.add_argument("--marker")
    p.add_argument("--detail", type=int, default=0)
    p.add_argument("--percentage", type=int, default=100)
    p.add_argument("--frame-current", type=int)
    p.add_argument("--cameras", type=int, default=1)
    p.add_argument("--view-layers", type=int, default=1)
    p.add_argument("--first-layer-off", action="store_true")
    p.add_argument("--format", default="OPEN_EXR", choices=["OPEN_EXR", "PNG", "TIFF"])
    p.add_argument("--color-depth", default="32", choices=["8", "16", "32"])
    p.add_argument("--view")
    p.add_argument("--look")
    p.add_argument("--exposure", type=float)
    p.add_argument("--gamma", type=float)
    p.add_argument("--curve-mapping", action="store_true")
    p.add_argument("--dither", type=float)
    p.add_argument("--transparent", action="store_true")
    p.add_argument("--output-view")
    return p.parse_args(argv)


def material(name, color, roughness=0.5, metallic=0.0, emission=None):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Metallic"].default_value = metallic
    if emission:
        bsdf.inputs["Emission"].default_value = (*emission, 1.0)
        bsdf.inputs["Emission Strength"].default_value = 4.0
    return m


def add(obj_op, mat, smooth=False, **kw):
    obj_op(**kw)
    obj = bpy.context.active_object
    obj.data.materials.append(mat)
    if smooth:
        bpy.ops.object.shade_smooth()
    return obj


def world(colour):
    # A uniform world colour (a Background node of strength 1).
    w = bpy.data.worlds.new("World")
    w.use_nodes = True
    w.node_tree.nodes["Background"].inputs["Color"].default_value = (*colour, 1)
    bpy.context.scene.world = w


def light(kind, location, energy, **kw):
    # A light of `kind` (POINT, SPOT, AREA, SUN); `kw` sets its data's other properties.
    bpy.ops.object.light_add(type=kind, location=location)
    data = bpy.context.active_object.data
    data.energy = energy
    for key, value in kw.items():
        setattr(data, key, value)


MISBEHAVE = """import os, time, bpy
renders = [0]
def misbehave(*args):
    renders[0] += 1
    if renders[0] == 3 and not os.path.exists({marker!r}):
        open({marker!r}, "w").close()
        if {kind!r} == "crash":
            os.kill(os.getpid(), 9)
        time.sleep(600)
bpy.app.handlers.render_pre.append(misbehave)
"""


def main():
    a = parse()
    first, _, last = a.frames.partition("-")
    first, last = int(first), int(last or first)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = a.samples
    scene.cycles.use_adaptive_sampling = a.adaptive
    scene.cycles.use_denoising = a.denoise
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = a.percentage
    settings = scene.render.image_settings
    settings.file_format = a.format
    # PNG and TIFF take 8 or 16 bits.
    settings.color_depth = a.color_depth if a.format == "OPEN_EXR" or a.color_depth == "16" else "8"
    settings.color_mode = "RGBA"
    scene.frame_start, scene.frame_end = first, last
    scene.frame_current = a.frame_current if a.frame_current is not None else first
    scene.render.film_transparent = a.transparent
    view = scene.view_settings
    if a.view:
        view.view_transform = a.view
    if a.look:
        view.look = a.look
    if a.exposure is not None:
        view.exposure = a.exposure
    if a.gamma is not None:
        view.gamma = a.gamma
    view.use_curve_mapping = a.curve_mapping
    if a.dither is not None:
        scene.render.dither_intensity = a.dither
    if a.output_view:
        settings.color_management = "OVERRIDE"
        settings.view_settings.view_transform = a.output_view

    world((0.05, 0.07, 0.1))

    add(bpy.ops.mesh.primitive_plane_add, material("Floor", (0.6, 0.6, 0.55), 0.8), size=20)
    add(bpy.ops.mesh.primitive_uv_sphere_add, material("Glossy", (0.8, 0.2, 0.1), 0.15), True,
        location=(-1.2, 0.5, 1), radius=1, segments=32 + 32 * (a.detail > 0), ring_count=16)
    add(bpy.ops.mesh.primitive_ico_sphere_add, material("Metal", (0.9, 0.9, 0.9), 0.25, 1.0),
        location=(1.4, 1.2, 0.8), radius=0.8, subdivisions=3)
    add(bpy.ops.mesh.primitive_cylinder_add, material("Lamp", (1, 1, 1), emission=(1, 0.8, 0.5)),
        location=(2.5, -1.5, 0.3), radius=0.3, depth=0.6)
    for i in range(a.detail):
        for j in range(a.detail):
            add(bpy.ops.mesh.primitive_uv_sphere_add,
                material(f"S{i}_{j}", (0.2 + 0.6 * i / a.detail, 0.5, 0.9 - 0.6 * j / a.detail), 0.1),
                True, location=(-4 + 8 * i / a.detail, 4 + 0.5 * j, 0.3), radius=0.3)

    # The animated object: a cube sliding and turning over the frame range.
    cube = add(bpy.ops.mesh.primitive_cube_add, material("Blue", (0.1, 0.3, 0.9), 0.4),
               location=(0, -1, 0.5), size=1)
    cube.keyframe_insert("location", frame=first)
    cube.keyframe_insert("rotation_euler", frame=first)
    cube.location.x += 1.5
    cube.rotation_euler.z += 1.0
    cube.keyframe_insert("location", frame=max(last, first + 1))
    cube.keyframe_insert("rotation_euler", frame=max(last, first + 1))

    light("AREA", (-2, -3, 5), 600, size=2)

    if not a.no_camera:
        for i in range(a.cameras):  # the first as always, the others from further left
            bpy.ops.object.camera_add(location=(-3 * i, -9 + i, 3.2 + 0.5 * i),
                                      rotation=(1.28, 0, -0.3 * i))
            bpy.context.active_object.name = "Camera" if i == 0 else f"Camera.{i}"
            scene.camera = bpy.context.active_object

    colours = [(0.9, 0.3, 0.1), (0.1, 0.8, 0.3), (0.2, 0.3, 0.9)]
    for i in range(1, a.view_layers):
        layer = scene.view_layers.new(f"Layer {i}")
        flat = bpy.data.materials.new(f"Flat {i}")
        flat.use_nodes = True
        bsdf = flat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*colours[(i - 1) % len(colours)], 1.0)
        layer.material_override = flat
    if a.first_layer_off:
        scene.view_layers[0].use = False

    if a.autoexec_marker:
        text = bpy.data.texts.new("autoexec_marker.py")
        text.write(f"open({a.autoexec_marker!r}, 'w').write('scripts ran')\n")
        text.use_module = True  # registered: runs on load when autoexec is allowed

    if a.misbehave:
        text = bpy.data.texts.new("misbehave.py")
        text.write(MISBEHAVE.format(kind=a.misbehave, marker=a.marker))
        text.use_module = True

    bpy.context.preferences.filepaths.save_version = 0  # no OUT.blend1 backup beside it
    bpy.ops.wm.save_as_mainfile(filepath=a.output, compress=True)


if __name__ == "__main__":  # make_export_scene.py imports its helpers
    main()
