# The round trip between a Blender action and the glTF that untangle reads and writes:
# export with Blender's own glTF exporter, read untangle's keys back, and write them into the
# action in the bones' own rotation mode. The conventions are those of the exporter in Debian's
# Blender 3.4 (io_scene_gltf2 3.4, gltf2_blender_gather_animation_samplers.py):
#   - a key at frame f is written at f / scene.render.fps seconds;
#   - a bone's glTF rotation is  C · basis,  with C = parent.matrix_local⁻¹ · bone.matrix_local
#     (rest of the bone in its parent's frame), or  Y-up · bone.matrix_local  for a root bone;
#   - keys are written as keyed (no sampling) when every channel of a bone is keyed at the same
#     frames with one interpolation; otherwise the exporter samples every frame;
#   - nodes without keys are written as posed at the current frame (export_current_frame);
#   - Euler keys are read as XYZ whatever the bone's order, axis-angle keys' angles as degrees:
#     bones keyed so are refused (unexportable_rotations).
# tests/blender/test_addon.py checks these: an exported action read back equals the action.
import bpy
import mathutils

from . import gltf_read

_Y_UP = mathutils.Matrix(((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)))
_INTERPOLATION = {"LINEAR": "LINEAR", "STEP": "CONSTANT", "CUBICSPLINE": "BEZIER"}
TIME_TOLERANCE = 1e-5  # seconds: the same key in two files (times are stored as float)
VALUE_TOLERANCE = 1e-6  # a quaternion component that moved less is the same key (float storage)


class RoundTripError(Exception):
    pass


def numpy_problem():
    """None when Blender's glTF add-on can run here, else what to install. Debian's Blender 3.4
    does not pull in python3-numpy (its exporter needs it), and its importer still uses np.bool,
    which numpy 1.24 removed: the alias (np.bool was Python's bool) is put back for it."""
    try:
        import numpy
    except ImportError:
        return "Blender's glTF exporter needs numpy: install it (Debian: apt-get install python3-numpy)"
    if "bool" not in numpy.__dict__:
        numpy.bool = bool
    return None


def character_objects(scene, armature):
    """The armature, its parents and the meshes it moves: its descendants and the meshes deformed
    by it. The parents are exported too: without them Blender 3.4's exporter samples every frame
    (a "truncated tree"), and then fails on keyed bones."""
    objects = [armature]
    parent = armature.parent
    while parent is not None:
        objects.append(parent)
        parent = parent.parent
    for o in scene.objects:
        if o.type != "MESH" or o is armature:
            continue
        deformed = any(m.type == "ARMATURE" and m.object is armature for m in o.modifiers)
        parent = o.parent
        while parent is not None and parent is not armature:
            parent = parent.parent
        if deformed or parent is armature:
            objects.append(o)
    return objects


def unexportable_rotations(armature):
    """Bones whose rotation keys Blender 3.4's exporter writes wrongly when it writes them as
    keyed: Euler orders other than XYZ (read as XYZ) and axis-angle (its angle read as degrees)."""
    action = armature.animation_data.action
    keyed = {fc.data_path for fc in action.fcurves}
    bad = []
    for pose_bone in armature.pose.bones:
        path, _ = _channels(pose_bone)
        if pose_bone.rotation_mode not in ("QUATERNION", "XYZ") and path in keyed:
            bad.append(f"{pose_bone.name} ({pose_bone.rotation_mode})")
    return bad


def export(context, armature, path):
    """Writes the armature, its meshes and its active action to `path` (.glb) with Blender's
    exporter, keys as keyed; the selection is restored afterwards."""
    problem = numpy_problem()
    if problem:
        raise RoundTripError(problem)
    bad = unexportable_rotations(armature)
    if bad:
        raise RoundTripError(f"Blender 3.4's glTF exporter writes the keys of {', '.join(bad[:3])}"
                             f"{' and more' if len(bad) > 3 else ''} wrongly: key these bones as Quaternion or XYZ Euler")
    view_layer = context.view_layer
    selected = [o for o in view_layer.objects if o.select_get()]
    active = view_layer.objects.active
    objects = character_objects(context.scene, armature)
    hidden = [o.name for o in objects if not o.visible_get()]
    if hidden:
        raise RoundTripError(f"hidden objects cannot be exported: {', '.join(hidden)} (show them first)")
    scene = context.scene
    frame = scene.frame_current, scene.frame_subframe
    try:
        for o in selected:
            o.select_set(False)
        for o in objects:
            o.select_set(True)
        view_layer.objects.active = armature
        # Nodes as posed at the action's first frame: bones that are posed but not keyed keep
        # that pose (the rest pose otherwise), and objects parented to bones keep their place
        # (3.4's exporter misplaces them at another frame, or at rest when the armature moves).
        scene.frame_set(int(armature.animation_data.action.frame_range[0]))
        result = bpy.ops.export_scene.gltf(
            filepath=path, export_format="GLB", use_selection=True, export_yup=True, export_apply=False,
            export_animations=True, export_force_sampling=False, export_nla_strips=False, export_frame_range=False,
            export_current_frame=True, export_def_bones=False, export_skins=True, export_morph=True,
            export_materials="NONE", export_anim_single_armature=True)
    finally:
        scene.frame_set(frame[0], subframe=frame[1])
        for o in objects:
            o.select_set(False)
        for o in selected:
            o.select_set(True)
        view_layer.objects.active = active
    if "FINISHED" not in result:
        raise RoundTripError(f"Blender's glTF exporter did not finish writing {path}")


def correction(bone):
    """C of the exporter for a bone (bpy.types.Bone): its glTF rotation is C · basis."""
    if bone.parent is None:
        return _Y_UP @ bone.matrix_local.to_3x3()
    return bone.parent.matrix_local.to_3x3().inverted() @ bone.matrix_local.to_3x3()


def to_basis(bone, xyzw):
    """The pose bone's rotation (basis) whose export is the glTF rotation xyzw."""
    q = mathutils.Quaternion((xyzw[3], xyzw[0], xyzw[1], xyzw[2])).normalized()
    return (correction(bone).inverted() @ q.to_matrix()).to_quaternion()


def to_gltf(bone, basis):
    """The glTF rotation (x, y, z, w) the exporter writes for the basis rotation `basis`."""
    q = (correction(bone) @ basis.to_matrix()).to_quaternion()
    return (q.x, q.y, q.z, q.w)


def _channels(pose_bone):
    """(data path, channel count) of the bone's rotation in its rotation mode."""
    path = f'pose.bones["{bpy.utils.escape_identifier(pose_bone.name)}"]'
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        return path + ".rotation_quaternion", 4
    if mode == "AXIS_ANGLE":
        return path + ".rotation_axis_angle", 4
    return path + ".rotation_euler", 3


def _values(pose_bone, basis, current):
    """`basis` in the bone's rotation mode, continuous with `current` (the channels' values there):
    the quaternion of the same sign, the XYZ Euler angles nearest."""
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        q = basis.copy()
        if q.dot(mathutils.Quaternion(current)) < 0.0:
            q.negate()
        return list(q)
    return list(basis.to_euler(mode, mathutils.Euler(current, mode)))  # XYZ (unexportable_rotations)


def _pose_values(pose_bone):
    return list(pose_bone.rotation_quaternion if pose_bone.rotation_mode == "QUATERNION" else pose_bone.rotation_euler)


def _set_key(fcurve, frame, value, key_type, interpolation):
    """Inserts or moves the key at `frame`; an existing key keeps its type and its handles' shape."""
    for point in fcurve.keyframe_points:
        if abs(point.co.x - frame) < 1e-3:
            delta = value - point.co.y
            point.co.y = value
            point.handle_left.y += delta
            point.handle_right.y += delta
            return False
    point = fcurve.keyframe_points.insert(frame, value, options={"FAST"})
    point.type = key_type
    point.interpolation = interpolation
    return True


def _interpolation_near(fcurve, frame, fallback):
    before = [p for p in fcurve.keyframe_points if p.co.x < frame]
    after = [p for p in fcurve.keyframe_points if p.co.x > frame]
    if before:
        return before[-1].interpolation
    return after[0].interpolation if after else fallback


def apply_keys(scene, armature, sent, received, key_type):
    """Writes into the armature's action every rotation key of `received` (untangle's output)
    that `sent` (the export untangle read) does not hold at that time with that value: new keys
    as `key_type`, changed ones in place. Returns {"added": n, "changed": n, "bones": [names]}."""
    action = armature.animation_data.action
    fps = scene.render.fps
    before = gltf_read.rotation_keys(sent)
    after = gltf_read.rotation_keys(received)
    # Every edit first, checked, so that nothing is written when one cannot be.
    edited = []
    for name, (interpolation, times, values) in sorted(after.items()):
        old = before.get(name, ("LINEAR", [], []))
        edits = []
        for t, xyzw in zip(times, values):
            same = [v for s, v in zip(old[1], old[2]) if abs(s - t) < TIME_TOLERANCE]
            if not same or max(abs(a - b) for a, b in zip(same[0], xyzw)) > VALUE_TOLERANCE:
                edits.append((t, xyzw))
        if not edits:
            continue
        pose_bone = armature.pose.bones.get(name)
        if pose_bone is None:
            raise RoundTripError(f"untangle changed the rotation of '{name}', which is not a bone of {armature.name}")
        if pose_bone.rotation_mode not in ("QUATERNION", "XYZ"):
            raise RoundTripError(f"untangle turned {name}, whose rotation mode {pose_bone.rotation_mode} Blender 3.4's "
                                 "glTF exporter writes wrongly: set it to Quaternion or XYZ Euler")
        edited.append((pose_bone, interpolation, edits))
    added = changed = 0
    bones = []
    for pose_bone, interpolation, edits in edited:
        name = pose_bone.name
        path, count = _channels(pose_bone)
        fcurves = [action.fcurves.find(path, index=i) for i in range(count)]
        rest = _pose_values(pose_bone)
        for i in range(count):
            if fcurves[i] is None:  # the bone held its pose all along: keep it so outside the new keys
                fcurves[i] = action.fcurves.new(path, index=i, action_group=name)
        for t, xyzw in edits:
            frame = t * fps
            current = [fc.evaluate(frame) if len(fc.keyframe_points) else rest[i] for i, fc in enumerate(fcurves)]
            value = _values(pose_bone, to_basis(pose_bone.bone, xyzw), current)
            fallback = _INTERPOLATION.get(interpolation, "LINEAR")
            modes = [_interpolation_near(fc, frame, fallback) for fc in fcurves]
            results = [_set_key(fc, frame, v, key_type, m) for fc, v, m in zip(fcurves, value, modes)]
            if any(results):
                added += 1
            else:
                changed += 1
        for fc in fcurves:
            fc.update()
        bones.append(name)
    return {"added": added, "changed": changed, "bones": bones}
