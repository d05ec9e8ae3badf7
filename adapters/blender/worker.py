# The Blender side of the dispatcher's blender engine. Blender runs it once per rank:
#
#   blender -b -noaudio -Y FILE.blend --python worker.py -- --fd N
#
# It keeps the loaded file (and, with use_persistent_data, Cycles' synced scene) for the whole
# job and answers requests read from the socket on fd N, one JSON object per line:
#
#   {"op": "info", "scene":, "camera":, "view_layer":}
#                                          -> {"ok": true, "width":, "height":, "samples":,
#                                              "frame_current":, "frame_start":, ..., "color":}
#   {"op": "files"}                        -> {"ok": true, "files": [absolute paths]}
#   {"op": "setup", ...options}            -> {"ok": true, "notes": [...], ...}
#   {"op": "render", "frame":, "x0":, "y0":, "x1":, "y1":, "border": [min_x, max_x, min_y, max_y],
#    "sample_begin":, "sample_end":, "whole": bool, "output": PATH}  -> {"ok": true}
#   {"op": "quit"}                         -> (exits)
#
# and {"error": "..."} when a request fails. Rectangles use the dispatcher's convention: pixels,
# top-left origin, half-open. Results travel as files and answers, never through Blender's log.
import json
import os
import socket
import sys
import time
import traceback

import bpy


def arguments():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 2 or argv[0] != "--fd":
        raise SystemExit("worker.py: expected '-- --fd N' after the Blender arguments")
    return int(argv[1])


class Failure(Exception):
    """A request that cannot be served; the message goes to the dispatcher as it is."""


def blender_error(exc):
    """Blender's own words for a failed operator: its report lines, without the type prefix."""
    text = str(exc).strip()
    return text if text.startswith("Error:") else "Error: " + text


class Worker:
    def __init__(self):
        self.scene = None
        self.layer = None
        self.scene_effects = {}  # whole-frame effects the scene had on, restored on whole frames
        self.frame = None
        self.camera = None  # the job's camera, set again after every frame change

    def pick_scene(self, name):
        if not name:
            return bpy.context.scene
        scene = bpy.data.scenes.get(name)
        if scene is None:
            names = ", ".join(repr(s.name) for s in bpy.data.scenes)
            raise Failure(f"[blender] scene: the file has no scene {name!r} (it has {names})")
        return scene

    def pick_camera(self, scene, name):
        if not name:
            return scene.camera
        camera = bpy.data.objects.get(name)
        if camera is None or camera.type != "CAMERA":
            cams = ", ".join(repr(o.name) for o in bpy.data.objects if o.type == "CAMERA")
            raise Failure(f"[blender] camera: the file has no camera object {name!r}"
                          f" (cameras: {cams or 'none'})")
        return camera

    def pick_layer(self, scene, name):
        if name:
            if name not in scene.view_layers:
                names = ", ".join(repr(v.name) for v in scene.view_layers)
                raise Failure(f"[blender] view_layer: scene {scene.name!r} has no view layer "
                              f"{name!r} (it has {names})")
            return name
        used = [v.name for v in scene.view_layers if v.use]
        # Blender's own output file shows the first rendered layer: render only that one.
        return used[0] if used else scene.view_layers[0].name

    def info(self, req):
        """What the file says: the dispatcher's defaults for the keys the job leaves alone."""
        scene = self.pick_scene(req.get("scene", ""))
        render, image = scene.render, scene.render.image_settings
        camera = self.pick_camera(scene, req.get("camera", ""))
        layer = self.pick_layer(scene, req.get("view_layer", ""))
        pct = render.resolution_percentage
        # Image output may override the scene's colour management (Blender 3.4's
        # image_settings.color_management); Blender writes render output through it.
        override = image.color_management == "OVERRIDE"
        managed = image if override else scene
        view, display = managed.view_settings, managed.display_settings
        return {"ok": True, "scene": scene.name,
                "frame_start": scene.frame_start, "frame_end": scene.frame_end,
                "frame_step": scene.frame_step, "frame_current": scene.frame_current,
                "resolution": [render.resolution_x, render.resolution_y, pct],
                # Blender's own rounding of the percentage (BKE_render_resolution).
                "width": render.resolution_x * pct // 100,
                "height": render.resolution_y * pct // 100,
                "samples": scene.cycles.samples,
                "camera": camera.name if camera else "",
                "view_layer": layer,
                "file_format": image.file_format, "color_depth": image.color_depth,
                "color_mode": image.color_mode, "film_transparent": render.film_transparent,
                "dither": render.dither_intensity,
                "color": {"config": ocio_config(), "override": override,
                          "display": display.display_device, "view": view.view_transform,
                          "look": view.look, "exposure": view.exposure, "gamma": view.gamma,
                          "curve_mapping": view.use_curve_mapping}}

    def files(self, req):
        """The file and every external file it uses (images, linked libraries, caches)."""
        used = [bpy.data.filepath]
        used += bpy.utils.blend_paths(absolute=True, packed=False, local=False)
        return {"ok": True, "files": sorted({os.path.normpath(p) for p in used
                                             if os.path.isfile(p)})}

    def setup(self, req):
        scene = self.scene = self.pick_scene(req.get("scene", ""))
        notes = []
        if bpy.app.autoexec_fail:
            notes.append("blender: the scripts stored in the .blend (registered text blocks, "
                         "Python drivers) did not run; --trust-scene runs them, at your own risk")
        render = scene.render
        if render.engine != "CYCLES":
            notes.append(f"blender: the scene's render engine {render.engine} is replaced by "
                         "Cycles (the only one that renders headless here and splits into buckets)")
            render.engine = "CYCLES"

        if req.get("camera"):
            self.camera = scene.camera = self.pick_camera(scene, req["camera"])
        self.layer = self.pick_layer(scene, req.get("view_layer", ""))
        # Only that layer renders. Not render(layer=...): from its second call on, Blender 3.4
        # renders a layer with another layer's material override (measured).
        for layer in scene.view_layers:
            layer.use = layer.name == self.layer

        # The job's size: the file's own unless the job gave one (the dispatcher's notes say).
        width, height = req["width"], req["height"]
        render.resolution_x, render.resolution_y = width, height
        render.resolution_percentage = 100
        if render.use_border:
            notes.append("blender: the .blend's render border is not used: the dispatcher "
                         "renders the whole frame")

        cycles = scene.cycles
        cycles.device = req.get("device", "CPU")
        if req.get("seed") is not None and req["seed"] != cycles.seed:
            notes.append(f"blender: Cycles seed {req['seed']} (the job's seed), the .blend says "
                         f"{cycles.seed}")
            cycles.seed = req["seed"]
        if render.use_multiview:
            notes.append("blender: stereo / multi-view is off: one view is rendered")
            render.use_multiview = False
        if cycles.time_limit > 0:
            notes.append("blender: the scene's render time limit is off (it would make a "
                         "bucket's samples depend on the machine's speed)")
            cycles.time_limit = 0

        # Effects that look at neighbouring pixels or at the whole image: kept for buckets that
        # are the whole frame with all its samples, off for smaller ones (they would make seams).
        has_strips = bool(scene.sequence_editor and scene.sequence_editor.sequences_all)
        self.scene_effects = {
            "adaptive sampling": (cycles, "use_adaptive_sampling", cycles.use_adaptive_sampling),
            "denoising": (cycles, "use_denoising", cycles.use_denoising),
            "compositing": (render, "use_compositing",
                            render.use_compositing and scene.use_nodes),
            "the sequencer": (render, "use_sequencer", render.use_sequencer and has_strips),
            "the burnt-in stamp": (render, "use_stamp", render.use_stamp),
        }
        on = [name for name, (_, _, value) in self.scene_effects.items() if value]
        if on:
            notes.append("blender: " + " and ".join(on) + " of the scene " +
                         ("is" if len(on) == 1 else "are") + " off for buckets smaller than the "
                         "frame (they would make seams); whole-frame buckets keep them")

        render.use_persistent_data = True  # keep the synced scene between buckets
        render.use_crop_to_border = True   # the tile file holds the bucket's pixels only
        settings = render.image_settings
        settings.file_format = "OPEN_EXR"
        settings.color_mode = "RGBA"
        settings.color_depth = "32"
        settings.exr_codec = "NONE"        # the file is read back at once: no time on compression
        settings.use_zbuffer = False
        settings.use_preview = False

        # A first render of one row: catches what only rendering finds (no camera, say)
        # before any bucket, and syncs the scene for the first frame.
        frame = req["warmup_frame"]
        self.render({"frame": frame, "x0": 0, "y0": 0, "x1": width, "y1": 1,
                     "border": [0.0, 1.0, (height - 0.5) / height, 1.0],  # the top row
                     "sample_begin": 0, "sample_end": 1, "whole": False,
                     "output": req["warmup_output"]})
        return {"ok": True, "scene": scene.name, "layer": self.layer, "notes": notes}

    def render(self, req):
        if self.scene is None:
            raise Failure("internal: render before setup")
        scene, render, cycles = self.scene, self.scene.render, self.scene.cycles
        frame = req["frame"]
        if frame != self.frame:
            scene.frame_set(frame)  # the scene's clock, drivers and camera markers follow
            if self.camera is not None:
                scene.camera = self.camera
            self.frame = frame

        width, height = render.resolution_x, render.resolution_y
        x0, y0, x1, y1 = req["x0"], req["y0"], req["x1"], req["y1"]
        if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
            raise Failure(f"internal: rectangle {x0},{y0}-{x1},{y1} is outside the "
                          f"{width}x{height} frame")
        whole_rect = (x0, y0, x1, y1) == (0, 0, width, height)
        render.use_border = not whole_rect
        if not whole_rect:
            # Fractions made by the dispatcher to hit the pixels exactly (bottom-left origin).
            (render.border_min_x, render.border_max_x,
             render.border_min_y, render.border_max_y) = req["border"]

        cycles.sample_offset = req["sample_begin"]
        cycles.samples = req["sample_end"] - req["sample_begin"]
        for owner, prop, value in self.scene_effects.values():
            setattr(owner, prop, value and req["whole"])

        try:
            bpy.ops.render.render(write_still=False, scene=scene.name)
            result = bpy.data.images["Render Result"]
            result.save_render(req["output"], scene=scene)
        except RuntimeError as exc:
            raise Failure(blender_error(exc)) from None
        return {"ok": True}


def ocio_config():
    """The OpenColorIO config Blender uses: $OCIO, else its datafiles' colormanagement."""
    env = os.environ.get("OCIO", "")
    if env and os.path.isfile(env):
        return os.path.abspath(env)
    for kind in ("USER", "LOCAL", "SYSTEM"):
        path = os.path.join(bpy.utils.resource_path(kind), "datafiles", "colormanagement",
                            "config.ocio")
        if os.path.isfile(path):
            return path
    return ""


def serve(fd):
    sock = socket.socket(fileno=fd)
    requests = sock.makefile("rb")
    worker = Worker()
    handlers = {"info": worker.info, "files": worker.files, "setup": worker.setup,
                "render": worker.render}
    for line in requests:
        req = json.loads(line)
        op = req.get("op")
        if op == "quit":
            break
        started = time.perf_counter()
        try:
            handler = handlers.get(op)
            if handler is None:
                raise Failure(f"internal: unknown request {op!r}")
            answer = handler(req)
        except Failure as exc:
            answer = {"error": str(exc)}
        except Exception:  # a bug here, or bpy refusing something: say where
            lines = traceback.format_exc().strip().splitlines()
            answer = {"error": "Python exception in the blender worker: " + lines[-1],
                      "traceback": "\n".join(lines)}
        answer["seconds"] = time.perf_counter() - started
        sock.sendall((json.dumps(answer) + "\n").encode())
    sys.stdout.flush()


serve(arguments())
