# Exports a .blend scene to POV-Ray's language with Blender's bundled render_povray add-on,
# headless (ENGINE-FACTS). Run by `dispatcher compare`:
#   blender -b -noaudio -Y SCENE.blend --python blend_to_pov.py --python-exit-code 3 -- \
#       OUT_DIR NAME WIDTH HEIGHT RADIOSITY(on|off)
# Writes OUT_DIR/NAME.pov (the add-on renders it once with povray, as it always does).
import sys

import addon_utils
import bpy

out_dir, name, width, height, radiosity = sys.argv[sys.argv.index("--") + 1:][:5]
addon_utils.enable("render_povray", default_set=True)
scene = bpy.context.scene
scene.render.engine = "POVRAY_RENDER"
scene.pov.tempfiles_enable = False
scene.pov.deletefiles_enable = False
scene.pov.scene_path = out_dir.rstrip("/") + "/"
scene.pov.scene_name = name
scene.render.resolution_x = int(width)
scene.render.resolution_y = int(height)
scene.render.resolution_percentage = 100
if radiosity == "off":
    # Radiosity is global illumination; the built-in engine refuses it.
    scene.pov.radio_enable = False
bpy.ops.render.render(write_still=True)
