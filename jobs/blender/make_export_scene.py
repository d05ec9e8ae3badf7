# Writes the small Cycles scenes that check the .blend -> .pov export (blend_to_scene.py):
#
#   blender -b --factory-startup -noaudio --python jobs/blender/make_export_scene.py -- OUT.blend \
#       [--scene objects|POINT|SPOT|AREA|SUN] [--width 64] [--height 48] [--samples 16]
#
# objects: a red diffuse sphere, a metallic sphere, a blue cube and a grey floor under a sky
# colour, lit by an area light, and a text object behind the floor (which the export notes).
# lens: a glass sphere on a floor before an emitting panel, seen through a lens with depth of
# field.
# rough: a rough gold sphere, a rough glass sphere and a glossy red plastic sphere (Principled
# specular 0.5) on a floor under a sky colour, lit by an area light.
# textured: a floor and a sphere whose base colour is an Image Texture node on their UV maps (a
# checker PNG this script draws, packed into the .blend), under a sun and a sky colour.
# POINT, SPOT, AREA, SUN: a white diffuse plane lit straight from above by one light of that
# kind and a black world, seen from above (the units check: the plane's centre has a known
# radiance in both engines).
# The view transform is Standard, so an EXR holds Cycles' linear radiance.
import argparse
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_scene  # noqa: E402  (its helpers: materials, objects)


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="make_export_scene.py")
    p.add_argument("output")
    p.add_argument("--scene", default="objects",
                   choices=["objects", "lens", "rough", "textured", "POINT", "SPOT", "AREA",
                            "SUN"])
    p.add_argument("--width", type=int, default=64)
    p.add_argument("--height", type=int, default=48)
    p.add_argument("--samples", type=int, default=16)
    return p.parse_args(argv)


def material(name, color, roughness=0.5, metallic=0.0):
    # No dielectric coat (Principled specular 0): the export does not carry it.
    m = make_scene.material(name, color, roughness, metallic)
    m.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = \
        0.0 if metallic == 0 else 0.5
    return m


add, world, light = make_scene.add, make_scene.world, make_scene.light


def objects():
    world((0.2, 0.3, 0.5))
    add(bpy.ops.mesh.primitive_plane_add, material("Floor", (0.5, 0.5, 0.5), 0.8), size=20)
    add(bpy.ops.mesh.primitive_uv_sphere_add, material("Red", (0.8, 0.05, 0.05), 0.6), True,
        location=(-1.2, 0, 1), radius=1, segments=24, ring_count=12)
    add(bpy.ops.mesh.primitive_uv_sphere_add, material("Metal", (0.9, 0.8, 0.6), 0.05, 1.0), True,
        location=(1.3, 0.8, 0.8), radius=0.8, segments=24, ring_count=12)
    add(bpy.ops.mesh.primitive_cube_add, material("Blue", (0.05, 0.1, 0.8), 0.6),
        location=(0.6, -1.6, 0.5), size=1)
    light("AREA", (-2, -3, 5), 800, size=2)
    # A text object outside the view: the export cannot carry it and must say so.
    bpy.ops.object.text_add(location=(0, 6, -3))
    bpy.ops.object.camera_add(location=(0, -8, 3.5), rotation=(1.2, 0, 0))


def lens():
    world((0.05, 0.05, 0.05))
    add(bpy.ops.mesh.primitive_plane_add, material("Floor", (0.6, 0.6, 0.6), 0.8), size=20)
    glass = material("Glass", (1, 1, 1), 0.0)
    bsdf = glass.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Transmission"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = 1.5
    add(bpy.ops.mesh.primitive_uv_sphere_add, glass, True, location=(0, 0, 1), radius=1,
        segments=32, ring_count=16)
    panel = make_scene.material("Panel", (0, 0, 0), 1.0, emission=(1.0, 0.9, 0.7))
    panel.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = 0.0
    add(bpy.ops.mesh.primitive_plane_add, panel, location=(0, 4, 2), rotation=(1.5708, 0, 0),
        size=3)
    light("AREA", (-2, -3, 5), 500, size=2)
    bpy.ops.object.camera_add(location=(0, -8, 3), rotation=(1.25, 0, 0))
    camera = bpy.context.active_object.data
    camera.dof.use_dof = True
    camera.dof.focus_distance = 8.0
    camera.dof.aperture_fstop = 1.0


def rough():
    world((0.2, 0.3, 0.5))
    add(bpy.ops.mesh.primitive_plane_add, material("Floor", (0.5, 0.5, 0.5), 0.8), size=20)
    sphere = dict(radius=0.8, segments=32, ring_count=16)
    add(bpy.ops.mesh.primitive_uv_sphere_add, material("RoughGold", (0.9, 0.7, 0.3), 0.35, 1.0),
        True, location=(-1.9, 0, 0.8), **sphere)
    glass = material("RoughGlass", (1, 1, 1), 0.25)
    bsdf = glass.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Transmission"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = 1.45
    add(bpy.ops.mesh.primitive_uv_sphere_add, glass, True, location=(0, 0, 0.8), **sphere)
    plastic = material("Plastic", (0.7, 0.08, 0.05), 0.3)
    plastic.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = 0.5
    add(bpy.ops.mesh.primitive_uv_sphere_add, plastic, True, location=(1.9, 0, 0.8), **sphere)
    for m in ("RoughGold", "RoughGlass", "Plastic"):
        # Single-scattering GGX, as the path model's lobes.
        bpy.data.materials[m].node_tree.nodes["Principled BSDF"].distribution = "GGX"
    light("AREA", (-2, -3, 5), 800, size=2)
    bpy.ops.object.camera_add(location=(0, -8, 3), rotation=(1.25, 0, 0))


def checker_image(path, size=64, squares=8):
    # Orange and dark blue squares, squares x squares of them, written as a PNG and packed.
    image = bpy.data.images.new("checker", size, size)
    px = []
    for y in range(size):
        for x in range(size):
            odd = (x * squares // size + y * squares // size) % 2
            px += (0.95, 0.6, 0.2, 1.0) if odd else (0.1, 0.15, 0.4, 1.0)
    image.pixels[:] = px
    image.filepath_raw = path
    image.file_format = "PNG"
    image.save()
    image.pack()
    return image


def textured(output):
    world((0.3, 0.35, 0.45))
    image = checker_image(os.path.splitext(output)[0] + "_checker.png")
    m = material("Checker", (1, 1, 1), 0.8)
    nodes, links = m.node_tree.nodes, m.node_tree.links
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Linear"
    links.new(tex.outputs["Color"], nodes["Principled BSDF"].inputs["Base Color"])
    add(bpy.ops.mesh.primitive_plane_add, m, size=6)
    add(bpy.ops.mesh.primitive_uv_sphere_add, m, True, location=(0.8, 0.6, 1), radius=1,
        segments=32, ring_count=16)
    light("SUN", (0, 0, 5), 3.0, angle=0)
    bpy.ops.object.camera_add(location=(0, -6.5, 4.5), rotation=(0.95, 0, 0))


def one_light(kind):
    world((0, 0, 0))
    add(bpy.ops.mesh.primitive_plane_add, material("White", (1, 1, 1), 1.0), size=20)
    if kind == "SUN":
        light("SUN", (0, 0, 3), 2.0, angle=0)
    elif kind == "AREA":
        light("AREA", (0, 0, 3), 100, size=0.5)
    else:
        light(kind, (0, 0, 3), 100, shadow_soft_size=0)
    bpy.ops.object.camera_add(location=(0, 0, 6), rotation=(0, 0, 0))


def main():
    a = parse()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = a.samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"
    scene.frame_start = scene.frame_end = scene.frame_current = 1
    if a.scene == "objects":
        objects()
    elif a.scene == "lens":
        lens()
    elif a.scene == "rough":
        rough()
    elif a.scene == "textured":
        textured(a.output)
    else:
        one_light(a.scene)
    scene.camera = bpy.context.active_object
    bpy.context.preferences.filepaths.save_version = 0
    bpy.ops.wm.save_as_mainfile(filepath=a.output, compress=True)


main()
