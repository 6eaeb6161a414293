# The round trip between a Blender action and the glTF that untangle reads and writes:
# export with Blender's own glTF exporter, read untangle's keys back, and write them into the
# action in the bones' own rotation mode. The conventions are those of the exporter in Debian's
# Blender 3.4 (io_scene_gltf2 3.4, gltf2_blender_gather_animation_samplers.py):
#   - a key at frame f is written at f / scene.render.fps seconds;
#   - a bone's glTF rotation is  C · basis,  with C = parent.matrix_local⁻¹ · bone.matrix_local
#     (rest of the bone in its parent's frame), or  Y-up · bone.matrix_local  for a root bone;
#   - keys are written as keyed (no sampling) when every channel of a bone is keyed at the same
#     frames with one interpolation; otherwise the exporter samples every frame;
#   - nodes without keys are written as posed at the current frame (export_current_frame).
# What the exported file cannot say the way Blender plays it is refused by name (problems()):
# Euler and axis-angle keys (glTF interpolates rotations as quaternions, Blender the channels;
# 3.4's exporter also reads every Euler order as XYZ and axis-angle angles as degrees), bones
# moved by constraints or drivers (written without their motion), negative frames.
# tests/blender/test_addon.py checks these: an exported action read back equals the action.
import bisect

import bpy
import mathutils

from . import gltf_read

_Y_UP = mathutils.Matrix(((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)))
_INTERPOLATION = {"LINEAR": "LINEAR", "STEP": "CONSTANT", "CUBICSPLINE": "BEZIER"}
TIME_TOLERANCE = 1e-5  # seconds: the same key in two files (times are stored as float)
VALUE_TOLERANCE = 1e-6  # a quaternion component that moved less is the same key (float storage)
FRAME_TOLERANCE = 1e-3  # a key time within this of a frame (times are float) is on that frame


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


def _with_parents(objects, o):
    while o is not None and o not in objects:
        objects.append(o)
        o = o.parent


def character_objects(scene, armature):
    """The armature, the meshes it moves (its descendants and the meshes deformed by it) and the
    parents of all of them. Parents are exported too: without them Blender 3.4's exporter samples
    every frame (a "truncated tree") and then fails on keyed bones."""
    objects = []
    _with_parents(objects, armature)
    for o in scene.objects:
        if o.type != "MESH":
            continue
        deformed = any(m.type == "ARMATURE" and m.object is armature for m in o.modifiers)
        parent = o.parent
        while parent is not None and parent is not armature:
            parent = parent.parent
        if deformed or parent is armature:
            _with_parents(objects, o)
    return objects


def _bone_path(pose_bone):
    return f'pose.bones["{bpy.utils.escape_identifier(pose_bone.name)}"]'


def _bone_heads(paths):
    """The 'pose.bones["NAME"]' start of each path that has one (quotes in NAME are escaped): a set,
    so that a rig's thousands of curves are looked at once, not once per bone."""
    prefix, heads = 'pose.bones["', set()
    for path in paths:
        if not path.startswith(prefix):
            continue
        i = len(prefix)
        while i < len(path) and path[i] != '"':
            i += 2 if path[i] == "\\" else 1
        heads.add(path[:i + 2])
    return heads


def first_key_frame(action):
    return min((p.co.x for fc in action.fcurves for p in fc.keyframe_points), default=0.0)


def problems(armature):
    """Why the export would not be the motion Blender plays, as sentences naming the bones (empty
    when it is)."""
    action = armature.animation_data.action
    keyed = _bone_heads(fc.data_path for fc in action.fcurves)
    rotations = _bone_heads(fc.data_path for fc in action.fcurves if ".rotation_" in fc.data_path)
    moving = (".location", ".rotation_quaternion", ".rotation_euler", ".rotation_axis_angle", ".scale")
    drivers = _bone_heads(d.data_path for d in armature.animation_data.drivers if not d.mute and d.data_path.endswith(moving))
    # Keyed or driven constraint settings (an influence keyed from 0 to 1) move the bone too.
    constraint_curves = _bone_heads(fc.data_path for fc in list(action.fcurves) + list(armature.animation_data.drivers)
                                    if ".constraints[" in fc.data_path)
    out = []

    def named(what, bones, fix):
        if bones:
            out.append(f"{what}: {', '.join(bones[:3])}{' and more' if len(bones) > 3 else ''} ({fix})")

    bones = armature.pose.bones
    named("rotations keyed in an Euler or axis-angle mode, which glTF plays along another path than Blender",
          [b.name for b in bones if b.rotation_mode != "QUATERNION" and _bone_path(b) in rotations], "key them as Quaternion (WXYZ)")
    named("bones moved by constraints, which the glTF export leaves out",
          [b.name for b in bones if any(not c.mute and c.is_valid and c.influence > 0.0 for c in b.constraints)
           or _bone_path(b) in constraint_curves], "bake the action or mute them")
    named("bones moved by drivers, which the glTF export leaves out", [b.name for b in bones if _bone_path(b) in drivers], "bake the action")
    if not any(_bone_path(b) in keyed for b in bones):
        out.append(f"the action {action.name} keys no bone of {armature.name}: nothing to check")
    first = first_key_frame(action)
    if first < 0.0:
        out.append(f"the action has keys at frame {first:g}; glTF has no negative times (move them to frame 0 or later)")
    if action.library or armature.library:
        out.append(f"{action.name if action.library else armature.name} is linked from a library, where keys written here "
                   "are not saved (make it local first)")
    return out


def export(context, armature, path):
    """Writes the armature, its meshes and its active action to `path` (.glb) with Blender's
    exporter, keys as keyed. The selection, the frame and the object mode are restored."""
    problem = numpy_problem()
    if problem:
        raise RoundTripError(problem)
    refused = problems(armature)
    if refused:
        raise RoundTripError("; ".join(refused))
    objects = character_objects(context.scene, armature)
    hidden = [o.name for o in objects if not o.visible_get()]
    if hidden:
        raise RoundTripError(f"hidden objects cannot be exported: {', '.join(hidden)} (show them first)")
    editing = [o.name for o in objects if o.mode == "EDIT"]
    if editing:
        raise RoundTripError(f"{', '.join(editing)} in Edit mode: leave Edit mode first (the exporter cannot read a mesh being edited)")
    view_layer, scene = context.view_layer, context.scene
    selected = [o for o in view_layer.objects if o.select_get()]
    active = view_layer.objects.active
    # The exporter leaves Pose and paint modes: every mode to restore, the active object's last
    # (weight painting keeps the armature in Pose mode beside the active mesh).
    modes = [(o, o.mode) for o in objects if o.mode != "OBJECT" and o is not active]
    if active is not None:
        modes.append((active, active.mode))
    frame = scene.frame_current, scene.frame_subframe
    unselectable = [o for o in objects if o.hide_select]
    try:
        for o in unselectable:
            o.hide_select = False
        for o in selected:
            o.select_set(False)
        for o in objects:
            o.select_set(True)
        view_layer.objects.active = armature
        # Nodes as posed at the action's first frame: bones that are posed but not keyed keep
        # that pose (the rest pose otherwise), and objects parented to bones keep their place
        # (3.4's exporter misplaces them at another frame, or at rest when the armature moves).
        # The active action only (not every action of the armature, as NLA tracks would add).
        scene.frame_set(int(first_key_frame(armature.animation_data.action)))
        try:
            result = bpy.ops.export_scene.gltf(
                filepath=path, export_format="GLB", use_selection=True, export_yup=True, export_apply=False,
                export_animations=True, export_force_sampling=False, export_nla_strips=False, export_frame_range=False,
                export_current_frame=True, export_def_bones=False, export_skins=True, export_morph=True,
                export_materials="NONE", export_anim_single_armature=False)
        except RuntimeError as e:  # the exporter's own failure: its last line says what
            lines = [line for line in str(e).splitlines() if line.strip()]
            raise RoundTripError(f"Blender's glTF exporter failed: {lines[-1] if lines else e}") from None
    finally:
        scene.frame_set(frame[0], subframe=frame[1])
        for o in objects:
            o.select_set(False)
        for o in selected:
            o.select_set(True)
        for o in unselectable:
            o.hide_select = True
        for o, mode in modes:
            view_layer.objects.active = o
            if o.mode != mode:
                bpy.ops.object.mode_set(mode=mode)
        view_layer.objects.active = active
    if "FINISHED" not in result:
        raise RoundTripError(f"Blender's glTF exporter did not finish writing {path}")
    if gltf_read.mesh_count(path) == 0:
        raise RoundTripError(f"{armature.name} moves no mesh (none deformed by it or parented to it): nothing to check")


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


def _quaternion_curves(action, pose_bone):
    """The bone's four rotation_quaternion F-curves, made where missing."""
    path = _bone_path(pose_bone) + ".rotation_quaternion"
    curves = [action.fcurves.find(path, index=i) for i in range(4)]
    return [c if c is not None else action.fcurves.new(path, index=i, action_group=pose_bone.name) for i, c in enumerate(curves)]


def _set_key(fcurve, frame, value, key_type, interpolation):
    """Inserts or moves the key at `frame`; an existing key keeps its type and its handles' shape."""
    for point in fcurve.keyframe_points:
        if abs(point.co.x - frame) < FRAME_TOLERANCE:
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


def apply_keys(armature, fps, sent, received, key_type):
    """Writes into the armature's action every rotation key of `received` (untangle's output)
    that `sent` (the export untangle read) does not hold at that time with that value: new keys
    as `key_type`, changed ones in place; `fps` is the frame rate both were written at. Returns
    {"added": n, "changed": n, "bones": [names]}."""
    action = armature.animation_data.action
    before = gltf_read.rotation_keys(sent)
    after = gltf_read.rotation_keys(received)
    # Every edit first, checked, so that nothing is written when one cannot be.
    edited = []
    for name, (interpolation, times, values) in sorted(after.items()):
        _, old_times, old_values = before.get(name, ("LINEAR", [], []))
        edits = []
        for t, xyzw in zip(times, values):
            i = bisect.bisect_left(old_times, t - TIME_TOLERANCE)  # key times are sorted
            same = i < len(old_times) and abs(old_times[i] - t) < TIME_TOLERANCE
            if not same or max(abs(a - b) for a, b in zip(old_values[i], xyzw)) > VALUE_TOLERANCE:
                edits.append((t, xyzw))
        if not edits:
            continue
        pose_bone = armature.pose.bones.get(name)
        if pose_bone is None:
            raise RoundTripError(f"untangle changed the rotation of '{name}', which is not a bone of {armature.name}")
        if pose_bone.rotation_mode != "QUATERNION":
            raise RoundTripError(f"untangle turned {name}, whose rotation mode is {pose_bone.rotation_mode}: "
                                 "set it to Quaternion (WXYZ) and run again")
        edited.append((pose_bone, interpolation, edits))
    added = changed = 0
    for pose_bone, interpolation, edits in edited:
        held = list(pose_bone.rotation_quaternion)  # a bone without keys holds its pose: kept outside the new keys
        curves = _quaternion_curves(action, pose_bone)
        for t, xyzw in edits:
            frame = t * fps
            if abs(frame - round(frame)) < FRAME_TOLERANCE:
                frame = float(round(frame))
            current = mathutils.Quaternion([c.evaluate(frame) if len(c.keyframe_points) else held[i] for i, c in enumerate(curves)])
            q = to_basis(pose_bone.bone, xyzw)
            if q.dot(current) < 0.0:  # the sign of the curve around it
                q.negate()
            fallback = _INTERPOLATION.get(interpolation, "LINEAR")
            if any([_set_key(c, frame, v, key_type, _interpolation_near(c, frame, fallback)) for c, v in zip(curves, q)]):
                added += 1
            else:
                changed += 1
        for c in curves:
            c.update()
    return {"added": added, "changed": changed, "bones": [b.name for b, _, _ in edited]}
