"""Renders a glTF file in Blender Cycles as the independent check of `ambient render --model lambert
--ia 1 --kd 0.3183099 --ka 0 --ks 0`: every material becomes a Diffuse BSDF of the file's base
colour (factor × texture, as Blender's glTF importer wires it; a MASK material's cut-away texels
become holes), the world a uniform white sky of radiance 1, no bounces (but through holes), so each
pixel is albedo · V_c. Linear EXR out, box filter of one pixel.

    blender -b -P scripts/cycles_lambert.py -- IN.gltf OUT.exr W H SPP EYE_X,Y,Z TARGET_X,Y,Z FOV_DEG [ENV ROTATION_DEG]

EYE and TARGET are in glTF coordinates (Y up); FOV is vertical. With ENV (an equirectangular .hdr
or .exr) the world is that map in place of the white sky, turned by ROTATION_DEG about glTF +Y by
the right-hand rule (+X towards −Z), as `ambient render --env ENV --env-rotation ROTATION_DEG`
reads it: Blender's Mapping node turns the lookup vector, so the content turns by the opposite
angle, and the rotation is set to −ROTATION_DEG about Blender's Z (glTF's +Y). Debian's Blender 3.4 needs
`numpy.bool = bool` before its glTF importer runs.
"""
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer uses the alias NumPy removed.

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
src, out, w, h, spp = argv[0], argv[1], int(argv[2]), int(argv[3]), int(argv[4])
eye = [float(v) for v in argv[5].split(",")]
target = [float(v) for v in argv[6].split(",")]
fov = float(argv[7])
env = argv[8] if len(argv) > 8 else None
rotation = float(argv[9]) if len(argv) > 9 else 0.0

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=src)


def to_blender(p):
    # The importer's axis change: glTF (x, y, z) with Y up is Blender (x, -z, y) with Z up.
    return Vector((p[0], -p[2], p[1]))


for mat in bpy.data.materials:
    if not mat.use_nodes:
        continue
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    principled = next((n for n in nodes if n.type == "BSDF_PRINCIPLED"), None)
    output = next((n for n in nodes if n.type == "OUTPUT_MATERIAL"), None)
    if principled is None or output is None:
        continue
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    base = principled.inputs["Base Color"]
    diffuse.inputs["Color"].default_value = base.default_value
    for link in list(base.links):
        links.new(link.from_socket, diffuse.inputs["Color"])
    for link in list(output.inputs["Surface"].links):
        links.remove(link)
    surface = diffuse.outputs["BSDF"]
    alpha = principled.inputs["Alpha"]
    if alpha.links and mat.blend_method == "CLIP":
        # glTF MASK: the texels under the cutoff are holes (a transparent BSDF), the rest diffuse.
        cut = nodes.new("ShaderNodeMath")
        cut.operation = "GREATER_THAN"
        cut.inputs[1].default_value = mat.alpha_threshold
        links.new(alpha.links[0].from_socket, cut.inputs[0])
        mix = nodes.new("ShaderNodeMixShader")
        hole = nodes.new("ShaderNodeBsdfTransparent")
        links.new(cut.outputs[0], mix.inputs["Fac"])
        links.new(hole.outputs["BSDF"], mix.inputs[1])
        links.new(diffuse.outputs["BSDF"], mix.inputs[2])
        surface = mix.outputs["Shader"]
    links.new(surface, output.inputs["Surface"])
    # Single-sided or not, Cycles shades both sides; the renderer culls back faces, which a
    # closed asset never shows.

# A primitive without a material has glTF's default one (base colour 1): white, not Blender's grey.
white = None
for obj in bpy.data.objects:
    if obj.type == "MESH" and not any(slot.material for slot in obj.material_slots):
        if white is None:
            white = bpy.data.materials.new("gltf default")
            white.use_nodes = True
            nodes = white.node_tree.nodes
            for n in list(nodes):
                if n.type != "OUTPUT_MATERIAL":
                    nodes.remove(n)
            diffuse = nodes.new("ShaderNodeBsdfDiffuse")
            diffuse.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
            output = next(n for n in nodes if n.type == "OUTPUT_MATERIAL")
            white.node_tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
        obj.data.materials.clear()
        obj.data.materials.append(white)

scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = spp
scene.cycles.use_denoising = False
# No bounces but through the holes of alpha-tested surfaces.
scene.cycles.max_bounces = 16
scene.cycles.diffuse_bounces = 0
scene.cycles.glossy_bounces = 0
scene.cycles.transmission_bounces = 0
scene.cycles.volume_bounces = 0
scene.cycles.transparent_max_bounces = 16
scene.cycles.filter_type = "BOX"
scene.cycles.filter_width = 1.0
scene.render.resolution_x, scene.render.resolution_y = w, h
scene.render.resolution_percentage = 100
# Missed rays are transparent black, as in the renderer (the sky still lights the surfaces).
scene.render.film_transparent = True
scene.view_settings.view_transform = "Standard"
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"

world = bpy.data.worlds.new("sky")
world.use_nodes = True
bg = world.node_tree.nodes["Background"]
bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
bg.inputs["Strength"].default_value = 1.0
if env is not None:
    tree = world.node_tree
    coords = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, -rotation * 3.141592653589793 / 180.0)
    texture = tree.nodes.new("ShaderNodeTexEnvironment")
    texture.image = bpy.data.images.load(env)
    texture.interpolation = "Linear"
    tree.links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
    tree.links.new(mapping.outputs["Vector"], texture.inputs["Vector"])
    tree.links.new(texture.outputs["Color"], bg.inputs["Color"])
scene.world = world

cam_data = bpy.data.cameras.new("camera")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle_y = fov * 3.141592653589793 / 180.0
cam_data.clip_start = 0.001
cam_data.clip_end = 1000.0
cam = bpy.data.objects.new("camera", cam_data)
scene.collection.objects.link(cam)
cam.location = to_blender(eye)
direction = to_blender(target) - cam.location
cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
scene.camera = cam
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
