# Writes the .blend agreement corpus: small Cycles scenes on which the built-in path model (on
# the scene that adapters/blender/blend_to_scene.py exports) and Cycles should render the same
# image. scripts/blend-agreement renders each with both engines and measures the difference.
#
#   blender -b --factory-startup -noaudio --python jobs/blender/make_agreement_corpus.py -- \
#       OUT_DIR [--scene NAME]... [--width 96] [--height 96] [--samples 64]
#
# Writes OUT_DIR/NAME.blend for each scene (all of them without --scene):
#   cornell        the Cornell box (white floor, ceiling and back wall, a red left and a green
#                  right wall, a tall and a short white block) lit by a square area light under
#                  the ceiling, pointing down; the camera looks in through the open side.
#   cornell_panel  the same box lit by an emitting square mesh (Principled emission) instead.
#   glossy         a dielectric sphere with a rough specular coat (Principled specular 0.5,
#                  roughness 0.25) on a grey floor under an area light and a grey sky.
#   metal          a smooth metallic sphere (roughness 0) beside a diffuse one, same setting.
#   glass          a smooth glass sphere (IOR 1.5) on the floor, same setting.
#   dof            three diffuse spheres at different depths seen at f/0.8, focused on the
#                  middle one.
#   floor_checker  a floor textured with Blender's procedural checker (a Checker Texture on a
#                  Diffuse BSDF's colour), two spheres, the area light and the sky.
#
# Diffuse surfaces are Diffuse BSDFs (Lambert's, as the path model's; see diffuse()), the
# others Principled BSDFs of specular 0 unless said (the export carries no dielectric coat).
# Render settings are Cycles' defaults except: no adaptive sampling, no denoising, the Standard
# view transform (display-referred sRGB, no Filmic curve), 32-bit EXR output, the same limit
# of 7 bounces for every kind of ray (the path model has one path depth: 8 vertices), and no
# clamping or glossy filter (Cycles' defaults clamp indirect light at 10 and blur glossy
# paths, biases that the path model does not have).
import argparse
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_scene  # noqa: E402  (its helpers: materials, objects)

SCENES = ["cornell", "cornell_panel", "glossy", "metal", "glass", "dof", "floor_checker"]
BOUNCES = 7


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="make_agreement_corpus.py")
    p.add_argument("out_dir")
    p.add_argument("--scene", action="append", choices=SCENES)
    p.add_argument("--width", type=int, default=96)
    p.add_argument("--height", type=int, default=96)
    p.add_argument("--samples", type=int, default=64)
    return p.parse_args(argv)


def material(name, color, roughness=0.5, metallic=0.0, specular=0.0):
    m = make_scene.material(name, color, roughness, metallic)
    m.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = specular
    return m


def diffuse(name, color):
    # Lambert's diffuse: a Diffuse BSDF of roughness 0 (the export writes it as the path
    # model's diffuse in its colour). Principled's diffuse is Burley's, with a
    # retro-reflection that the path model does not have: in the Cornell box Cycles' image was
    # 15 % brighter with it at roughness 1 (11 % darker at roughness 0) than with Lambert's.
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    m.diffuse_color = (*color, 1.0)
    nodes = m.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    m.node_tree.links.new(bsdf.outputs["BSDF"], nodes["Material Output"].inputs["Surface"])
    return m


add, world = make_scene.add, make_scene.world


def area_light(location, energy, size):
    make_scene.light("AREA", location, energy, size=size)


def camera(location, rotation, lens=50.0):
    bpy.ops.object.camera_add(location=location, rotation=rotation)
    cam = bpy.context.active_object
    cam.data.lens = lens
    return cam


def cornell_box():
    # The box spans x and y in [-1, 1], z in [0, 2]; its open side faces -y.
    world((0, 0, 0))
    white = diffuse("White", (0.73, 0.73, 0.73))
    red = diffuse("Red", (0.63, 0.065, 0.05))
    green = diffuse("Green", (0.14, 0.45, 0.091))
    plane = bpy.ops.mesh.primitive_plane_add
    add(plane, white, location=(0, 0, 0), size=2)  # floor
    add(plane, white, location=(0, 0, 2), rotation=(3.14159265, 0, 0), size=2)  # ceiling
    add(plane, white, location=(0, 1, 1), rotation=(1.5707963, 0, 0), size=2)  # back
    add(plane, red, location=(-1, 0, 1), rotation=(0, 1.5707963, 0), size=2)  # left
    add(plane, green, location=(1, 0, 1), rotation=(0, -1.5707963, 0), size=2)  # right
    tall = add(bpy.ops.mesh.primitive_cube_add, white, location=(-0.35, 0.3, 0.6),
               rotation=(0, 0, 0.3), size=1)
    tall.scale = (0.55, 0.55, 1.2)
    add(bpy.ops.mesh.primitive_cube_add, white, location=(0.4, -0.35, 0.3),
        rotation=(0, 0, -0.3), size=0.6)
    camera((0, -3.9, 1), (1.5707963, 0, 0), lens=38)


def cornell():
    cornell_box()
    area_light((0, 0, 1.98), 12, 0.5)


def cornell_panel():
    cornell_box()
    # A square of 0.5 m under the ceiling, facing down, emitting from both sides.
    panel = make_scene.material("Panel", (0, 0, 0), 1.0, emission=(1.0, 1.0, 1.0))
    bsdf = panel.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Specular"].default_value = 0.0
    bsdf.inputs["Emission Strength"].default_value = 12.0
    add(bpy.ops.mesh.primitive_plane_add, panel, location=(0, 0, 1.98),
        rotation=(3.14159265, 0, 0), size=0.5)


def sphere(mat, location, radius):
    add(bpy.ops.mesh.primitive_uv_sphere_add, mat, True, location=location, radius=radius,
        segments=48, ring_count=24)


def stage(floor=None):
    # A grey floor, a grey sky, an area light up to the left, a camera looking down a little.
    world((0.25, 0.25, 0.25))
    add(bpy.ops.mesh.primitive_plane_add, floor or diffuse("Floor", (0.5, 0.5, 0.5)),
        size=12)
    area_light((-2, -2, 4), 300, 1.5)
    camera((0, -6, 2.2), (1.26, 0, 0))


def glossy():
    stage()
    sphere(material("Glossy", (0.1, 0.25, 0.7), 0.25, specular=0.5), (0, 0, 1), 1)


def metal():
    stage()
    sphere(material("Metal", (0.95, 0.75, 0.45), 0.0, metallic=1.0), (0.6, 0.3, 1), 1)
    sphere(diffuse("Red", (0.7, 0.1, 0.08)), (-1.3, -0.6, 0.6), 0.6)


def glass():
    stage()
    m = material("Glass", (1, 1, 1), 0.0)
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Transmission"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = 1.5
    sphere(m, (0, 0, 1), 1)
    sphere(diffuse("Red", (0.7, 0.1, 0.08)), (-0.8, 2.5, 0.6), 0.6)


def dof():
    stage()
    for i, (x, y) in enumerate([(-1.5, -2.5), (0, 0), (1.5, 3)]):
        colour = [(0.7, 0.1, 0.08), (0.1, 0.6, 0.15), (0.1, 0.2, 0.7)][i]
        sphere(diffuse(f"Ball{i}", colour), (x, y, 0.7), 0.7)
    data = bpy.context.scene.objects["Camera"].data
    data.dof.use_dof = True
    data.dof.focus_distance = 6.0
    data.dof.aperture_fstop = 0.8


def floor_checker():
    floor = diffuse("Checker", (0.5, 0.5, 0.5))  # Lambert's, as the other diffuse surfaces
    nodes, links = floor.node_tree.nodes, floor.node_tree.links
    checker = nodes.new("ShaderNodeTexChecker")
    checker.inputs["Color1"].default_value = (0.8, 0.8, 0.8, 1)
    checker.inputs["Color2"].default_value = (0.1, 0.1, 0.1, 1)
    checker.inputs["Scale"].default_value = 6.0
    links.new(checker.outputs["Color"], nodes["Diffuse BSDF"].inputs["Color"])
    stage(floor)
    sphere(diffuse("Red", (0.7, 0.1, 0.08)), (-0.8, 0, 0.8), 0.8)
    sphere(diffuse("White", (0.8, 0.8, 0.8)), (1.0, 0.8, 0.6), 0.6)


def settings(a):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = a.samples
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.max_bounces = cycles.diffuse_bounces = cycles.glossy_bounces = BOUNCES
    cycles.transmission_bounces = cycles.transparent_max_bounces = BOUNCES
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
    cycles.blur_glossy = 0.0
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.frame_start = scene.frame_end = scene.frame_current = 1


def main():
    a = parse()
    os.makedirs(a.out_dir, exist_ok=True)
    for name in a.scene or SCENES:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        settings(a)
        globals()[name]()
        scene = bpy.context.scene
        scene.camera = scene.objects["Camera"]
        bpy.context.preferences.filepaths.save_version = 0
        bpy.ops.wm.save_as_mainfile(filepath=os.path.join(a.out_dir, name + ".blend"),
                                    compress=True)


main()
