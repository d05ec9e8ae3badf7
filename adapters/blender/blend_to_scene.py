# Exports a .blend scene to the built-in engine's subset of POV-Ray's language (which POV-Ray
# reads too), so that `dispatcher compare` gives the built-in engine the scene Cycles renders.
# Run headless by `dispatcher compare`:
#   blender -b -noaudio -Y SCENE.blend --python blend_to_scene.py --python-exit-code 3 -- \
#       OUT_DIR NAME WIDTH HEIGHT
# Writes OUT_DIR/NAME.pov, OUT_DIR/NAME.notes.txt, one line per thing the scene has that the
# export could not carry (or carried only approximately), and OUT_DIR/NAME.settings.txt, the
# render settings of Cycles' that the built-in engine has too, as `KEY=VALUE` job settings.
#
# Blender is right-handed with Z up, POV-Ray left-handed with Y up: a point (x, y, z) is written
# <x, z, y>, which swaps the handedness along with the axes.
#
# Materials follow the path model's reading of a finish (adapters/builtin/SUBSET.md, "The path
# model"): `diffuse` is Lambertian albedo, `reflection` a mirror, `filter` with an `ior` a smooth
# dielectric, `emission` emitted radiance, and `ambient 0` everywhere (Cycles has no ambient term).
# Rough metal, rough glass and the Principled specular layer are its rough surfaces ("Rough
# surfaces"): a metallic or Fresnel `reflection { }` with a `specular` highlight whose
# `roughness` gives the GGX alpha (Blender's alpha = roughness^2).
#
# Light units. The built-in engine follows POV-Ray: a point light of colour I lights a surface
# facing it at angle theta with irradiance pi * I * cos(theta), whatever the distance d, unless
# it fades: `fade_distance D fade_power 2` multiplies that by 2 / (1 + (d / D)^2), which is
# 2 D^2 / d^2 to within (D / d)^2 for d >> D. A white Lambertian surface (albedo 1, BRDF 1/pi)
# then has radiance I * cos(theta) * 2 D^2 / d^2.
# Cycles (Blender's manual, "Light Objects"; Cycles' light code):
# - point and spot lights of power P watts radiate P / (4 pi) W/sr in every direction (a spot
#   only masks that), so the irradiance is P cos / (4 pi d^2) and the white surface's radiance
#   P cos / (4 pi^2 d^2). Hence I = P / (8 pi^2 D^2).
# - an area light of power P and area A is a one-sided Lambertian emitter of radiance
#   P / (4 A) (Cycles' own scale: Blender's manual leaves the factor out, and it is not
#   P / (pi A), which would emit exactly P): far from it, on its axis, the irradiance is
#   P cos / (4 d^2), pi times a point light's, and it falls off with the cosine at the light.
#   Written as a spotlight of `tightness 1` and a 90 degree cone (that cosine) spread over an
#   `area_light` with `area_illumination on`: I = P / (8 pi D^2).
# - a sun of strength S W/m^2 gives the irradiance S cos, the white surface's radiance
#   S cos / pi: a point light without fading far along the sun's direction, I = S / pi.
# The measured check (tests/e2e/blend_export_e2e.cpp renders a white plane under each light with
# Cycles and with the path model and compares their linear values at the centre) agrees to a
# few percent.
# The world's background colour times its strength is the radiance Cycles gives every ray that
# leaves the scene; the path model's `background` is exactly that.
import math
import os
import shutil
import sys

import bpy
import mathutils

FADE_DISTANCE = 1e-3  # scene units: lights fade as 1/d^2 to within (1e-3 / d)^2
SUN_DISTANCE = 1e5  # times the scene's size: a sun's direction changes by less than 1e-5 rad


def vec(v):
    return "<{:.7g}, {:.7g}, {:.7g}>".format(v[0], v[2], v[1])


def rgb(c):
    return "rgb <{:.6g}, {:.6g}, {:.6g}>".format(c[0], c[1], c[2])


# Below this GGX alpha a lobe is smooth (the path model's kMinAlpha, microfacet.h).
MIN_ALPHA = 1e-4


def rough_finish(alpha):
    # The finish keywords of a rough surface of GGX alpha: POV-Ray's `roughness` r is the
    # Blinn exponent 1/r of the highlight, which approximates the lobe of alpha
    # sqrt(2 r / (1 + 2 r)) (SUBSET.md); POV-Ray draws it as that highlight at full strength.
    alpha = min(alpha, 0.99)
    return ["specular 1", f"roughness {alpha * alpha / (2 * (1 - alpha * alpha)):.6g}"]


def luminance(c):
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


# Image files the built-in engine (and POV-Ray) read, by Blender's file format.
IMAGE_FORMATS = {"PNG": ("png", ".png"), "JPEG": ("jpeg", ".jpg"), "TARGA": ("tga", ".tga"),
                 "TIFF": ("tiff", ".tif"), "OPEN_EXR": ("exr", ".exr"), "HDR": ("hdr", ".hdr")}


class Export:
    def __init__(self, width, height, out_dir="."):
        self.width, self.height = width, height
        self.out_dir = out_dir
        self.images = {}  # Blender image name -> the file written beside the .pov
        self.scene = bpy.context.scene
        self.depsgraph = bpy.context.evaluated_depsgraph_get()
        self.notes = []
        self.out = []
        self.noted = set()
        self.settings = []

    def note(self, text):
        if text not in self.noted:
            self.noted.add(text)
            self.notes.append(text)

    # The camera: its world matrix gives the axes, the lens and sensor the field of view.
    def camera(self):
        cam = self.scene.camera
        if cam is None:
            raise SystemExit("the scene has no camera")
        data = cam.data
        m = cam.matrix_world.normalized()
        loc = m.translation
        right = m.col[0].xyz.normalized()
        up = m.col[1].xyz.normalized()
        forward = -m.col[2].xyz.normalized()
        aspect = self.width / self.height
        fit = data.sensor_fit
        if fit == "AUTO":
            fit = "HORIZONTAL" if self.width >= self.height else "VERTICAL"
            sensor = data.sensor_width
        else:
            sensor = data.sensor_width if fit == "HORIZONTAL" else data.sensor_height
        if data.shift_x or data.shift_y:
            self.note(f"camera '{cam.name}': lens shift ({data.shift_x:g}, {data.shift_y:g}) "
                      "not carried")
        lines = ["camera {"]
        if data.type == "ORTHO":
            # ortho_scale spans the fitted dimension.
            if fit == "HORIZONTAL":
                w, h = data.ortho_scale, data.ortho_scale / aspect
            else:
                w, h = data.ortho_scale * aspect, data.ortho_scale
            lines += ["  orthographic", f"  location {vec(loc)}", f"  direction {vec(forward)}",
                      f"  right {vec(right * w)}", f"  up {vec(up * h)}"]
        else:
            if data.type != "PERSP":
                self.note(f"camera '{cam.name}': {data.type.lower()} projection written as "
                          "perspective")
            half = sensor / (2 * data.lens)  # tan of half the fitted field of view
            tan_h = half if fit == "HORIZONTAL" else half * aspect
            lines += ["  perspective", f"  location {vec(loc)}",
                      f"  direction {vec(forward * (0.5 * aspect / tan_h))}",
                      f"  right {vec(right * aspect)}", f"  up {vec(up)}"]
            dof = data.dof
            if dof.use_dof:
                if dof.focus_object is not None:
                    target = dof.focus_object.matrix_world.translation
                    distance = (target - loc).dot(forward)
                else:
                    distance = dof.focus_distance
                # Cycles' lens radius: focal length / (2 f-stop), the focal length in metres
                # over the scene's unit scale; the subset's `aperture` is the lens diameter.
                unit = self.scene.unit_settings.scale_length or 1.0
                radius = data.lens * 1e-3 / (2 * dof.aperture_fstop) / unit
                if dof.aperture_blades >= 3:
                    self.note(f"camera '{cam.name}': a polygonal aperture written as a disc")
                lines += [f"  aperture {2 * radius:.7g}",
                          f"  focal_point {vec(loc + forward * max(distance, 1e-6))}"]
        lines.append("}")
        self.out.append("\n".join(lines))

    def world(self):
        world = self.scene.world
        colour = (0.0, 0.0, 0.0)
        if world is None:
            pass
        elif not world.use_nodes:
            colour = tuple(world.color)
        else:
            out = next((n for n in world.node_tree.nodes
                        if n.bl_idname == "ShaderNodeOutputWorld" and n.is_active_output), None)
            link = out.inputs["Surface"].links[0] if out and out.inputs["Surface"].is_linked \
                else None
            bg = link.from_node if link else None
            if bg is None:
                pass
            elif bg.bl_idname != "ShaderNodeBackground":
                self.note(f"world '{world.name}': a {bg.bl_label} node setup, not carried "
                          "(black sky)")
            else:
                c, s = bg.inputs["Color"], bg.inputs["Strength"]
                if c.is_linked or s.is_linked:
                    self.note(f"world '{world.name}': a linked background (an environment "
                              "texture or node setup), written as its unlinked colour")
                colour = tuple(v * s.default_value for v in c.default_value[:3])
            if out and out.inputs["Volume"].is_linked:
                self.note(f"world '{world.name}': volume not carried")
        # The path model lights the scene with what escaping rays see: a uniform sky.
        self.out.append(f"background {{ {rgb(colour)} }}")

    # The finish of one material slot, as the path model reads it.
    def material(self, mat, owner):
        if mat is None:
            return "texture { pigment { rgb 0.8 } finish { ambient 0 diffuse 1 } }"
        name = f"material '{mat.name}'"
        bsdf = None
        if mat.use_nodes and mat.node_tree:
            out = next((n for n in mat.node_tree.nodes
                        if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output),
                       None)
            if out and out.inputs["Volume"].is_linked:
                self.note(f"{name}: volume not carried")
            if out and out.inputs["Displacement"].is_linked:
                self.note(f"{name}: displacement not carried")
            node = out.inputs["Surface"].links[0].from_node \
                if out and out.inputs["Surface"].is_linked else None
            if node is not None and node.bl_idname == "ShaderNodeBsdfPrincipled":
                bsdf = node
            elif node is not None and node.bl_idname == "ShaderNodeBsdfDiffuse":
                return self.diffuse_bsdf(name, node, owner)
            elif node is not None:
                self.note(f"{name}: a {node.bl_label} surface, not a Principled BSDF: written "
                          "as diffuse in the viewport colour")
        if bsdf is None:
            return ("texture { pigment { " + rgb(mat.diffuse_color) +
                    " } finish { ambient 0 diffuse 1 } }")

        def value(key):
            socket = bsdf.inputs[key]
            if socket.is_linked:
                self.linked(name, key, socket)
            return socket.default_value

        base = list(value("Base Color")[:3])
        image = None
        if bsdf.inputs["Base Color"].is_linked:
            image = self.image_pigment(bsdf.inputs["Base Color"], owner)
            base = self.linked_colour(bsdf.inputs["Base Color"], base, image is not None)
        metallic = min(max(value("Metallic"), 0.0), 1.0)
        roughness = value("Roughness")
        transmission = min(max(value("Transmission"), 0.0), 1.0)
        ior = value("IOR")
        emission = [c * value("Emission Strength") for c in value("Emission")[:3]]
        specular = max(value("Specular"), 0.0)
        alpha = roughness * roughness
        if 0 < metallic < 1 and transmission <= 0.5 and specular > 0:
            self.note(f"{name}: specular {specular:g} (a dielectric coat) under metallic "
                      f"{metallic:g} not carried")
        for key in ("Subsurface", "Sheen", "Clearcoat"):
            if value(key) > 0:
                self.note(f"{name}: {key.lower()} {value(key):g} not carried")
        if value("Alpha") < 1:
            self.note(f"{name}: alpha {value('Alpha'):g} not carried (opaque)")
        if bsdf.inputs["Normal"].is_linked:
            self.note(f"{name}: normal map not carried")
        pigment, finish, interior = rgb(base), ["ambient 0"], ""
        if image:
            pigment = image  # glass and emitters below write the image's average colour
        if transmission > 0.5 and metallic < 0.5:
            # A dielectric tinted by the base colour: smooth, or rough with the Fresnel
            # reflection of its ior.
            pigment = "rgbf <{:.6g}, {:.6g}, {:.6g}, 1>".format(*base)
            finish.append("diffuse 0")
            if alpha >= MIN_ALPHA:
                finish += rough_finish(alpha) + ["reflection { 0, 1 fresnel }", "conserve_energy"]
            interior = f" interior {{ ior {ior:.6g} }}"
        elif metallic > 0:
            if alpha >= MIN_ALPHA:
                # A rough conductor: Schlick's Fresnel from the base colour (f0 = `metallic`
                # times the pigment), over the diffuse rest.
                finish += [f"diffuse {1 - metallic:.6g}"] + rough_finish(alpha) + \
                    [f"reflection {{ {metallic:.6g} metallic 1 }}", "conserve_energy"]
            else:
                # A mirror tinted by the base colour, weight `metallic`; the rest diffuse.
                finish += [f"diffuse {1 - metallic:.6g}",
                           "reflection {}".format(rgb([metallic * c for c in base]))]
            if 0 < transmission <= 0.5:
                self.note(f"{name}: transmission {transmission:g} not carried")
        else:
            finish.append("diffuse 1")
            if specular > 0:
                # Principled's dielectric layer, f0 = 0.08 specular, as a Fresnel reflection of
                # that ior over the diffuse base (a smooth one at the smallest alpha).
                f0 = min(0.08 * specular, 0.99)
                finish += rough_finish(max(alpha, MIN_ALPHA * 10)) + \
                    ["reflection { 0, 1 fresnel }", "conserve_energy"]
                interior = " interior {{ ior {:.6g} }}".format(
                    (1 + math.sqrt(f0)) / (1 - math.sqrt(f0)))
            if 0 < transmission <= 0.5:
                self.note(f"{name}: transmission {transmission:g} not carried")
        if max(emission) > 0:
            # The subset's emission is the pigment times a number: the pigment takes the
            # emission's colour, the diffuse weight keeps the base colour's brightness.
            strength = max(emission)
            hue = [c / strength for c in emission]
            pigment = rgb(hue)
            diffuse = min(1.0, luminance(base) / max(luminance(hue), 1e-6)) \
                if "diffuse 1" in finish else 0
            finish = ["ambient 0", f"emission {strength:.6g}", f"diffuse {diffuse:.6g}"]
            if max(abs(a - b) for a, b in zip(hue, base)) > 1e-3 and max(base) > 0:
                self.note(f"{name}: emission and base colour differ: the diffuse part takes the "
                          "emission's hue")
            if metallic > 0 or transmission > 0.5:
                self.note(f"{name}: emission on metal or glass: written as an emitter")
        return (f"texture {{ pigment {{ {pigment} }} finish {{ {' '.join(finish)} }} }}"
                + interior)

    # A Diffuse BSDF: Lambert's diffuse (roughness 0; Cycles' Oren-Nayar above it, noted) in
    # its colour, which may be an image or checker texture as on a Principled base colour.
    def diffuse_bsdf(self, name, node, owner):
        colour = node.inputs["Color"]
        pigment = rgb(colour.default_value[:3])
        if colour.is_linked:
            mapped = self.image_pigment(colour, owner)
            pigment = mapped or rgb(self.linked_colour(colour, colour.default_value[:3]))
        if node.inputs["Roughness"].is_linked or node.inputs["Roughness"].default_value > 0:
            self.note(f"{name}: Diffuse BSDF roughness (Oren-Nayar) not carried: written as "
                      "Lambert's diffuse")
        if node.inputs["Normal"].is_linked:
            self.note(f"{name}: normal map not carried")
        return f"texture {{ pigment {{ {pigment} }} finish {{ ambient 0 diffuse 1 }} }}"

    def linked(self, name, key, socket):
        if key == "Base Color":
            return  # linked_colour says what it does
        node = socket.links[0].from_node
        self.note(f"{name}: {key} linked to a {node.bl_label} node, written as its unlinked "
                  f"value")

    # The Image Texture node linked straight to `socket` that the built-in engine can map as
    # Cycles does (UV coordinates of the mesh's render UV map, flat projection, Repeat), as a
    # `uv_mapping image_map` pigment with its image written beside the .pov; a Checker
    # Texture as checker_pigment gives it; else None.
    def image_pigment(self, socket, owner):
        node = socket.links[0].from_node
        if node.bl_idname == "ShaderNodeTexChecker":
            return self.checker_pigment(socket, owner)
        if node.bl_idname != "ShaderNodeTexImage" or node.image is None:
            return None
        if node.projection != "FLAT" or node.extension != "REPEAT":
            return None
        if socket.links[0].from_socket.name != "Color":
            return None
        vector = node.inputs["Vector"]
        if vector.is_linked and not self.reads_render_uv(vector, owner):
            return None
        if owner is None or self.render_uv_name(owner) is None:
            return None
        image = node.image
        written = self.write_image(image)
        if written is None:
            return None
        keyword, file = written
        options = [] if node.interpolation == "Closest" else ["interpolate 2"]
        if image.colorspace_settings.name in ("Non-Color", "Linear", "Raw") and not image.is_float:
            options.append("gamma 1")  # the file's values are linear, not sRGB-encoded
        return "uv_mapping image_map { " + " ".join([f'{keyword} "{file}"'] + options) + " }"

    # A Checker Texture node's Color linked straight to `socket` (its colours and scale
    # unlinked), on the object's generated or UV coordinates, as POV-Ray's checker of the same
    # squares, switching where Cycles' do. Else None.
    def checker_pigment(self, socket, owner):
        link = socket.links[0]
        node = link.from_node
        if link.from_socket.name != "Color" or owner is None or owner.type != "MESH" or \
                any(node.inputs[k].is_linked for k in ("Color1", "Color2", "Scale")):
            return None
        scale = node.inputs["Scale"].default_value
        if scale <= 0:
            return None
        # Cycles' Color1 is where floor(x) + floor(y) + floor(z) is odd, POV-Ray's first colour
        # where it is even; and Cycles takes each coordinate to (p + 1e-6) * 0.999999 before its
        # floor(), which decides the side of a surface at an integer (a flat floor's generated
        # z is 3 at the scale 6, which Cycles floors to 2). POV-Ray's checker nudges by 1e-10
        # only: Cycles' nudge comes first in the pattern's transforms.
        colours = " ".join("color " + rgb(node.inputs[k].default_value[:3])
                           for k in ("Color2", "Color1"))
        colours += f" scale {1 / 0.999999:.12g} translate -1e-6"
        vector = node.inputs["Vector"]
        if vector.is_linked:
            if not self.reads_render_uv(vector, owner):
                return None
            return f"uv_mapping checker {colours} scale {1 / scale:.9g}"
        # Generated coordinates: the mesh's texture space [loc - size, loc + size] as [0, 1].
        mesh = owner.data
        loc = mathutils.Vector(mesh.texspace_location)
        size = mathutils.Vector([v if v != 0 else 1.0 for v in mesh.texspace_size])
        # POV-Ray's axes are Blender's with y and z swapped (vec()).
        swap = mathutils.Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, 1, 0, 0), (0, 0, 0, 1)))
        to_world = swap @ owner.matrix_world @ mathutils.Matrix.Translation(loc - size) @ \
            mathutils.Matrix.Diagonal([2 * v / scale for v in size] + [1.0])
        rows = [to_world[j][i] for i in range(3) for j in range(3)] + \
            [to_world[j][3] for j in range(3)]
        return f"checker {colours} matrix <" + ", ".join(f"{v:.9g}" for v in rows) + ">"

    # Whether a texture node's linked Vector input reads `owner`'s render UV map: the Texture
    # Coordinate node's UV output, or a UV Map node naming that map (or none).
    def reads_render_uv(self, vector, owner):
        source = vector.links[0]
        name = self.render_uv_name(owner)
        if name is None:
            return False
        if source.from_node.bl_idname == "ShaderNodeTexCoord":
            return source.from_socket.name == "UV"
        return source.from_node.bl_idname == "ShaderNodeUVMap" and \
            source.from_node.uv_map in ("", name)

    # The name of the UV map Cycles reads for an image texture of `obj` (the one active for
    # rendering), or None when its mesh has none.
    @staticmethod
    def render_uv_name(obj):
        layers = obj.data.uv_layers if obj is not None and obj.type == "MESH" else []
        layer = next((l for l in layers if l.active_render), None) or \
            (layers.active if layers else None)
        return layer.name if layer is not None else None

    # Writes `image` beside the .pov (the packed file's bytes, a copy of its file, or, for a
    # generated image, its pixels as a PNG); (POV-Ray's file keyword, file name) or None.
    def write_image(self, image):
        if image.name in self.images:
            return self.images[image.name]
        result = None
        fmt = IMAGE_FORMATS.get(image.file_format)
        stem = "".join(c if c.isalnum() or c in "-_" else "_"
                       for c in os.path.splitext(image.name)[0])
        if fmt and image.packed_file is not None:
            file = stem + fmt[1]
            with open(os.path.join(self.out_dir, file), "wb") as f:
                f.write(image.packed_file.data)
            result = (fmt[0], file)
        elif fmt and image.source == "FILE" and os.path.isfile(bpy.path.abspath(image.filepath)):
            file = stem + fmt[1]
            shutil.copyfile(bpy.path.abspath(image.filepath), os.path.join(self.out_dir, file))
            result = (fmt[0], file)
        elif image.source == "GENERATED" and not image.is_float:
            file = stem + ".png"
            copy = image.copy()
            copy.filepath_raw = os.path.join(self.out_dir, file)
            copy.file_format = "PNG"
            copy.save()
            bpy.data.images.remove(copy)
            result = ("png", file)
        self.images[image.name] = result
        return result

    # A linked base colour: an image's average colour, else the socket's own value. `mapped`:
    # the image is also written as a uv-mapped image_map (where the finish allows it).
    def linked_colour(self, socket, fallback, mapped=False):
        node = socket.links[0].from_node
        name = f"material '{socket.node.id_data.name}'" if socket.node else "a material"
        for m in bpy.data.materials:
            if m.node_tree == socket.id_data:
                name = f"material '{m.name}'"
        if node.bl_idname == "ShaderNodeTexImage" and node.image is not None:
            image = node.image
            pixels = list(image.pixels[:])
            n = len(pixels) // max(image.channels, 1)
            if n > 0:
                ch = image.channels
                avg = [sum(pixels[i::ch]) / n for i in range(min(ch, 3))]
                while len(avg) < 3:
                    avg.append(avg[0])
                # Byte images hold display-encoded values; float ones linear light.
                if not image.is_float and image.colorspace_settings.name == "sRGB":
                    avg = [v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4
                           for v in avg]
                if not mapped:
                    self.note(f"{name}: image texture '{image.name}' on the base colour (not "
                              "plain UV-mapped with Repeat, or the mesh has no UV map), written "
                              "as the image's average colour")
                return avg
        if node.bl_idname == "ShaderNodeTexChecker" and mapped:
            return [(a + b) / 2 for a, b in zip(node.inputs["Color1"].default_value[:3],
                                                node.inputs["Color2"].default_value[:3])]
        self.note(f"{name}: base colour linked to a {node.bl_label} node, written as the "
                  "socket's unlinked colour")
        return fallback

    # One mesh2 per material slot that the triangles use, in world space.
    def mesh(self, obj, matrix):
        mesh = obj.to_mesh(preserve_all_data_layers=False, depsgraph=self.depsgraph)
        try:
            if hasattr(mesh, "calc_normals_split"):
                mesh.calc_normals_split()
            mesh.calc_loop_triangles()
            normal_matrix = matrix.to_3x3().inverted_safe().transposed()
            slots = obj.material_slots
            by_slot = {}
            for tri in mesh.loop_triangles:
                by_slot.setdefault(tri.material_index, []).append(tri)
            for index, tris in sorted(by_slot.items()):
                mat = slots[index].material if index < len(slots) else None
                self.mesh2(obj, mesh, tris, matrix, normal_matrix, mat)
        finally:
            obj.to_mesh_clear()

    def mesh2(self, obj, mesh, tris, matrix, normal_matrix, mat):
        verts, vindex, normals, nindex = [], {}, [], {}
        faces, face_normals = [], []
        uv_name = self.render_uv_name(obj.original)
        uv_layer = mesh.uv_layers.get(uv_name) if uv_name else None
        uvs, uvindex, face_uvs = [], {}, []

        def uv(loop):
            u, v = uv_layer.data[loop].uv
            key = (round(u, 7), round(v, 7))
            if key not in uvindex:
                uvindex[key] = len(uvs)
                uvs.append(key)
            return uvindex[key]

        def vertex(i):
            if i not in vindex:
                vindex[i] = len(verts)
                verts.append(matrix @ mesh.vertices[i].co)
            return vindex[i]

        def normal(n):
            n = (normal_matrix @ mathutils.Vector(n)).normalized()
            key = (round(n.x, 6), round(n.y, 6), round(n.z, 6))
            if key not in nindex:
                nindex[key] = len(normals)
                normals.append(n)
            return nindex[key]

        for tri in tris:
            faces.append([vertex(i) for i in tri.vertices])
            if uv_layer is not None:
                face_uvs.append([uv(loop) for loop in tri.loops])
            if tri.use_smooth:
                face_normals.append([normal(n) for n in tri.split_normals])
            else:
                face_normals.append([normal(tri.normal)] * 3)

        def block(keyword, items):
            return f"  {keyword} {{ {len(items)},\n    " + ",\n    ".join(items) + "\n  }"

        # The handedness swap of vec() reverses each triangle's winding; the normals say which
        # side is the front.
        lines = [f"// {obj.name}", "mesh2 {",
                 block("vertex_vectors", [vec(v) for v in verts]),
                 block("normal_vectors", [vec(n) for n in normals])]
        if uv_layer is not None:
            lines.append(block("uv_vectors", ["<{:.7g}, {:.7g}>".format(*t) for t in uvs]))
        lines += [block("face_indices", ["<{}, {}, {}>".format(*f) for f in faces]),
                  block("normal_indices", ["<{}, {}, {}>".format(*f) for f in face_normals])]
        if uv_layer is not None:
            lines.append(block("uv_indices", ["<{}, {}, {}>".format(*f) for f in face_uvs]))
        lines += ["  " + self.material(mat, obj.original), "}"]
        self.out.append("\n".join(lines))

    def light(self, obj, matrix, centre, size):
        light = obj.data
        m = matrix.normalized()
        pos = m.translation
        down = -m.col[2].xyz.normalized()  # where spots, areas and suns point
        colour = list(light.color)
        fade = f" fade_distance {FADE_DISTANCE:g} fade_power 2"
        k = 1 / (8 * math.pi ** 2 * FADE_DISTANCE ** 2)
        name = f"light '{obj.name}'"
        if light.type in ("POINT", "SPOT"):
            if light.shadow_soft_size > 0:
                self.note(f"{name}: radius {light.shadow_soft_size:g} written as a point (hard "
                          "shadows)")
            text = f"light_source {{ {vec(pos)}, {rgb([c * light.energy * k for c in colour])}"
            if light.type == "SPOT":
                # Cycles' cone: full strength inside acos(cos_half + (1 - cos_half) * blend),
                # nothing outside half the spot size; POV-Ray's radius and falloff are those
                # half-angles, with a smooth edge between.
                cos_half = math.cos(light.spot_size / 2)
                inner = math.acos(min(1.0, cos_half + (1 - cos_half) * light.spot_blend))
                text += (f" spotlight point_at {vec(pos + down)}"
                         f" radius {math.degrees(inner):.6g}"
                         f" falloff {math.degrees(light.spot_size / 2):.6g} tightness 0")
            self.out.append(text + fade + " }")
        elif light.type == "AREA":
            sx = light.size
            sy = light.size_y if light.shape in ("RECTANGLE", "ELLIPSE") else light.size
            ax = m.col[0].xyz.normalized() * sx
            ay = m.col[1].xyz.normalized() * sy
            circular = " circular" if light.shape in ("DISK", "ELLIPSE") else ""
            if light.spread < math.pi - 1e-3:
                self.note(f"{name}: spread {math.degrees(light.spread):g} degrees not carried "
                          "(180)")
            i = [c * light.energy * math.pi * k for c in colour]
            self.out.append(
                f"light_source {{ {vec(pos)}, {rgb(i)}\n"
                f"  area_light {vec(ax)}, {vec(ay)}, 5, 5 adaptive 1 jitter{circular}\n"
                f"  area_illumination on\n"
                f"  spotlight point_at {vec(pos + down)} radius 90 falloff 90 tightness 1\n"
                f" {fade}\n}}")
            self.area_light_surface(obj, pos, ax, ay, bool(circular), colour)
        elif light.type == "SUN":
            if light.angle > math.radians(1):
                self.note(f"{name}: angle {math.degrees(light.angle):g} degrees written as a "
                          "point (hard shadows)")
            far = centre - down * size * SUN_DISTANCE
            i = [c * light.energy / math.pi for c in colour]
            self.out.append(f"light_source {{ {vec(far)}, {rgb(i)} }}")
        else:
            self.note(f"{name}: a {light.type.lower()} light, not carried")

    # Cycles' area light is a surface that its glossy and transmission rays see (a mirror shows
    # it), while camera rays pass it (Blender 3.4) and diffuse bounces count its light by
    # sampling the light, which the light_source does. So the light is written a second time
    # as an emitter of its radiance, P / (4 A), that only those rays see: `no_image` hides it
    # from the camera, `no_radiosity` from rays after a diffuse bounce (nor is it sampled as
    # an emitter), `no_shadow` from shadow rays.
    def area_light_surface(self, obj, pos, ax, ay, circular, colour):
        light = obj.data
        if not (obj.visible_glossy or obj.visible_transmission) or light.cycles.is_portal:
            return
        if circular:  # an ellipse of axes ax, ay as 32 triangles about its centre
            n = 32
            rim = [pos + (ax * math.cos(2 * math.pi * j / n) + ay * math.sin(2 * math.pi * j / n))
                   / 2 for j in range(n)]
            tris = [(pos, rim[j], rim[(j + 1) % n]) for j in range(n)]
            area = math.pi * ax.length * ay.length / 4
        else:
            c = [pos + (ax * sx + ay * sy) / 2 for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            tris = [(c[0], c[1], c[2]), (c[0], c[2], c[3])]
            area = ax.length * ay.length
        if area <= 0:
            return
        strength = light.energy / (4 * area)
        self.note(f"light '{obj.name}': the area light seen in reflections and refractions is "
                  "written as an emitter lit on both sides (Cycles' is one-sided)")
        body = "\n".join(f"  triangle {{ {vec(a)}, {vec(b)}, {vec(d)} }}" for a, b, d in tris)
        self.out.append(
            f"// {obj.name}, as glossy and transmission rays see it\nmesh {{\n{body}\n"
            f"  texture {{ pigment {{ {rgb(colour)} }} finish {{ ambient 0 diffuse 0 emission "
            f"{strength:.6g} }} }}\n  no_image no_shadow no_radiosity\n}}")

    def objects(self):
        # The iterator's objects live only during the iteration: keep the originals and look
        # their evaluated forms up again.
        instances = []
        for inst in self.depsgraph.object_instances:
            source = inst.instance_object if inst.is_instance else inst.object
            instances.append((source.original, inst.matrix_world.copy()))
        instances = [(obj.evaluated_get(self.depsgraph), matrix) for obj, matrix in instances]
        # The scene's size, for placing suns.
        lo = mathutils.Vector((1e30,) * 3)
        hi = -lo
        for obj, matrix in instances:
            if obj.type == "MESH":
                for corner in obj.bound_box:
                    p = matrix @ mathutils.Vector(corner)
                    lo = mathutils.Vector(map(min, lo, p))
                    hi = mathutils.Vector(map(max, hi, p))
        size = max((hi - lo).length, 1.0) if hi.x >= lo.x else 1.0
        for obj, matrix in instances:
            if obj.original.hide_render:
                continue
            if obj.type == "MESH":
                for ps in obj.particle_systems:
                    if ps.settings.type == "HAIR":
                        self.note(f"object '{obj.name}': hair '{ps.name}' not carried")
                self.mesh(obj, matrix)
            elif obj.type == "LIGHT":
                self.light(obj, matrix, (lo + hi) / 2 if hi.x >= lo.x else lo * 0, size)
            elif obj.type in ("CAMERA", "EMPTY", "LIGHT_PROBE", "SPEAKER", "ARMATURE",
                              "LATTICE"):
                continue
            else:
                self.note(f"object '{obj.name}': a {obj.type.lower().replace('_', ' ')} object, "
                          "not carried (convert it to a mesh)")

    # Cycles' pixel filter: its Blackman-Harris window (by default 1.5 pixels wide) is the
    # path model's `pixel_filter` of that width; its box filter one pixel wide is the path
    # model's default.
    def render_settings(self):
        cycles = self.scene.cycles
        kind, width = cycles.pixel_filter_type, cycles.filter_width
        if kind == "BLACKMAN_HARRIS":
            self.settings.append(f"builtin.pixel_filter={width:.6g}")
        elif kind != "BOX" or abs(width - 1) > 1e-6:
            self.note(f"render: a {kind.lower().replace('_', '-')} pixel filter {width:g} px "
                      "wide, not carried (the built-in engine's box filter)")

    def write(self, out_dir, name):
        head = ["// Exported from " + (bpy.data.filepath or "an unsaved scene") +
                " by blend_to_scene.py", "#version 3.7;",
                "global_settings { assumed_gamma 1 ambient_light 0 }"]
        with open(f"{out_dir}/{name}.pov", "w") as f:
            f.write("\n".join(head + self.out) + "\n")
        with open(f"{out_dir}/{name}.notes.txt", "w") as f:
            f.write("".join(n + "\n" for n in self.notes))
        with open(f"{out_dir}/{name}.settings.txt", "w") as f:
            f.write("".join(s + "\n" for s in self.settings))


def main():
    out_dir, name, width, height = sys.argv[sys.argv.index("--") + 1:][:4]
    export = Export(int(width), int(height), out_dir.rstrip("/") or "/")
    export.camera()
    export.world()
    export.objects()
    export.render_settings()
    export.write(out_dir.rstrip("/") or "/", name)


main()
