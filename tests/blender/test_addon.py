# The Blender add-on (blender/untangle_blender), headless in Debian's Blender 3.4:
#   blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py -- \
#       --addon build/blender/untangle_blender.zip --untangle build/cli/untangle --shared ../shared
# On every scenario of ../shared/scenarios, imported with Blender's own importer: an export of the
# action read back equals the action (the round trip's conventions); Check finds and marks the
# collisions; Solve adds BREAKDOWN keys and leaves every original key as it was; `untangle check`
# on an export of the result finds no collision at 4 substeps, its rotations are those untangle
# wrote, and the motion as Blender itself plays it is free too; undo restores the action. Repair on a baked clip (CesiumMan's walk, a key on every frame)
# frees it the same way. What an export cannot say as Blender plays it is refused by name; only the
# active action is exported; mode, frame and selection come back; errors are reports.
import argparse
import json
import os
import subprocess
import sys
import tempfile

import bpy
import mathutils

args = argparse.ArgumentParser()
args.add_argument("--addon", required=True)
args.add_argument("--untangle", required=True)
args.add_argument("--shared", required=True)
args = args.parse_args(sys.argv[sys.argv.index("--") + 1:])

failures = []
workspace = tempfile.TemporaryDirectory(prefix="untangle-addon-test-")  # every file this test writes


def folder():
    return tempfile.mkdtemp(dir=workspace.name)


def expect(condition, message):
    if not condition:
        failures.append(message)
        print("FAILED:", message)


bpy.ops.preferences.addon_install(filepath=os.path.abspath(args.addon), overwrite=True)
bpy.ops.preferences.addon_enable(module="untangle_blender")
bpy.context.preferences.addons["untangle_blender"].preferences.executable = os.path.abspath(args.untangle)
from untangle_blender import gltf_read, roundtrip  # noqa: E402 (installed just above)


def clear():
    for collection in (bpy.data.objects, bpy.data.armatures, bpy.data.meshes, bpy.data.actions, bpy.data.materials):
        for item in list(collection):
            collection.remove(item)


def load(path, fps):
    clear()
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    bpy.ops.import_scene.gltf(filepath=path)
    armature = next(o for o in scene.objects if o.type == "ARMATURE")
    for o in scene.objects:
        o.select_set(False)
    armature.select_set(True)
    bpy.context.view_layer.objects.active = armature
    return armature


def keys(action):
    """{(data path, index): [(frame, value, type)]} of every F-curve."""
    return {(fc.data_path, fc.array_index): [(p.co.x, p.co.y, p.type) for p in fc.keyframe_points] for fc in action.fcurves}


def expect_export_is_the_action(armature, label):
    """The exporter's conventions as roundtrip.py states them: each bone's rotation keys, read
    back from an export, are roundtrip.to_gltf of the action's pose at the key's frame."""
    path = os.path.join(folder(), "export.glb")
    roundtrip.export(bpy.context, armature, path)
    fps = bpy.context.scene.render.fps
    checked = 0
    for name, (_, times, values) in gltf_read.rotation_keys(path).items():
        pose_bone = armature.pose.bones.get(name)
        if pose_bone is None:
            continue
        for t, xyzw in zip(times, values):
            frame = t * fps
            bpy.context.scene.frame_set(int(frame), subframe=frame - int(frame))
            expected = roundtrip.to_gltf(pose_bone.bone, pose_bone.matrix_basis.to_quaternion())
            error = min(max(abs(a - b) for a, b in zip(expected, xyzw)), max(abs(a + b) for a, b in zip(expected, xyzw)))
            expect(error < 1e-5, f"{label}: {name} at t={t}: exported {xyzw}, expected {expected}")
            checked += 1
    expect(checked > 0, f"{label}: no bone rotation key was exported")


def collisions_of(path, fps):
    """`untangle check` at 4 substeps of animation 0 of a file: (exit code, report)."""
    report = os.path.join(folder(), "check.json")
    code = subprocess.call([args.untangle, "check", path, "--animation", "0", "--fps", str(fps), "--substeps", "4", "-o", report],
                           stdout=subprocess.DEVNULL)
    with open(report) as f:
        return code, json.load(f)


def untangle_check(armature, fps):
    """`untangle check` at 4 substeps on an export of the action: (exit code, report)."""
    path = os.path.join(folder(), "result.glb")
    roundtrip.export(bpy.context, armature, path)
    return collisions_of(path, fps)


def played_collisions(armature, fps, substeps=4):
    """Collisions of the motion as Blender itself plays it, `substeps` samples a frame: a copy of
    the action stretched `substeps` times, exported sampled (Blender's evaluation at every frame),
    checked at one sample a frame."""
    scene, action = bpy.context.scene, armature.animation_data.action
    stretched = action.copy()
    for fc in stretched.fcurves:
        for p in fc.keyframe_points:
            p.co.x *= substeps
            p.handle_left.x *= substeps
            p.handle_right.x *= substeps
        fc.update()
    armature.animation_data.action = stretched
    scene.render.fps = fps * substeps
    path = os.path.join(folder(), "played.glb")
    try:
        objects = roundtrip.character_objects(scene, armature)
        for o in scene.objects:
            o.select_set(o in objects)
        bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", use_selection=True, export_animations=True,
                                  export_force_sampling=True, export_nla_strips=False, export_frame_range=False,
                                  export_current_frame=True, export_materials="NONE", export_anim_single_armature=False)
    finally:
        scene.render.fps = fps
        armature.animation_data.action = action
        bpy.data.actions.remove(stretched)
    report = os.path.join(folder(), "played.json")
    subprocess.call([args.untangle, "check", path, "--animation", "0", "--fps", str(fps * substeps), "--substeps", "1", "-o", report],
                    stdout=subprocess.DEVNULL)
    with open(report) as f:
        return json.load(f)["collisions"]


def untangle_solve(armature, fps):
    """What `untangle solve` itself writes for an export of the action (the add-on's options at
    their defaults): the rotation keys of its output (gltf_read.rotation_keys)."""
    where = folder()
    sent, received = os.path.join(where, "sent.glb"), os.path.join(where, "solved.glb")
    roundtrip.export(bpy.context, armature, sent)
    subprocess.call([args.untangle, "solve", sent, "--animation", "0", "--fps", repr(float(fps)), "--substeps", "4",
                     "--backend", "mesh", "--skin", "0.0", "-o", received], stdout=subprocess.DEVNULL)
    return gltf_read.rotation_keys(received)


def expect_rotations_as_untangle_wrote(armature, wrote, label):
    """Each rotation key untangle wrote is, in an export of the action, a key at the same time
    with the same rotation: the keys read back mean in Blender what they meant in the file."""
    path = os.path.join(folder(), "after.glb")
    roundtrip.export(bpy.context, armature, path)
    exported = gltf_read.rotation_keys(path)
    for name, (_, times, values) in wrote.items():
        got = dict(zip(*exported.get(name, ("", [], []))[1:]))
        for t, q in zip(times, values):
            near = [v for u, v in got.items() if abs(u - t) < roundtrip.TIME_TOLERANCE]
            error = min(max(abs(a - b) for a, b in zip(near[0], q)), max(abs(a + b) for a, b in zip(near[0], q))) if near else 1.0
            expect(error < 1e-5, f"{label}: {name} at t={t}: untangle wrote {q}, the action exports {near[:1]}")


def as_euler(armature, mode):
    """The action's quaternion rotations as Euler curves in `mode`, key for key."""
    action = armature.animation_data.action
    for pose_bone in armature.pose.bones:
        path = f'pose.bones["{pose_bone.name}"].rotation_quaternion'
        curves = [action.fcurves.find(path, index=i) for i in range(4)]
        if None in curves:
            continue
        frames = [p.co.x for p in curves[0].keyframe_points]
        pose_bone.rotation_mode = mode
        euler = [action.fcurves.new(f'pose.bones["{pose_bone.name}"].rotation_euler', index=i, action_group=pose_bone.name) for i in range(3)]
        previous = mathutils.Euler((0.0, 0.0, 0.0), mode)
        for frame in frames:
            previous = mathutils.Quaternion([c.evaluate(frame) for c in curves]).to_euler(mode, previous)
            for i in range(3):
                euler[i].keyframe_points.insert(frame, previous[i]).interpolation = "LINEAR"
        for c in curves:
            action.fcurves.remove(c)


def solve_scenario(glb, fps):
    label = os.path.basename(glb)
    armature = load(glb, fps)
    expect_export_is_the_action(armature, label)
    # The character survives the round trip: its export collides where the scenario does.
    _, given = collisions_of(glb, fps)
    bpy.context.scene.frame_set(7)  # the export does not depend on the frame shown
    _, exported = untangle_check(armature, fps)
    expect(given["colliding"] == exported["colliding"],
           f"{label}: the export collides at other samples than the file ({exported['collisions']} against {given['collisions']})")
    scene = bpy.context.scene
    expect(bpy.ops.untangle.check() == {"FINISHED"}, f"{label}: Check did not finish: {scene.untangle.status}")
    expect(len(scene.untangle.collisions) > 0 and any(m.name.startswith("untangle: ") for m in scene.timeline_markers),
           f"{label}: Check found no colliding frame (plain interpolation collides in every scenario)")
    original = keys(armature.animation_data.action)
    wrote = untangle_solve(armature, fps)
    bpy.ops.ed.undo_push(message="before Solve")
    result = bpy.ops.untangle.solve()
    bpy.ops.ed.undo_push(message="Solve")  # what the operator's UNDO flag does in the UI (not for scripts)
    print(f"{label}: {scene.untangle.status}")
    expect(result == {"FINISHED"}, f"{label}: Solve did not finish: {scene.untangle.status}")
    armature = bpy.data.objects[armature.name]
    after = keys(armature.animation_data.action)
    for channel, points in original.items():
        kept = [p for p in after.get(channel, []) if p[2] != "BREAKDOWN"]
        expect(kept == points, f"{label}: {channel}: the original keys changed: {points} -> {kept}")
    added = [(channel, p) for channel, points in after.items() for p in points if p[2] == "BREAKDOWN"]
    expect(len(added) > 0, f"{label}: Solve added no breakdown key")
    expect(all(abs(p[0] - round(p[0])) < 1e-3 for _, p in added), f"{label}: a breakdown key off the frames")
    expect_rotations_as_untangle_wrote(armature, wrote, label)
    code, report = untangle_check(armature, fps)
    expect(code == 0 and report["collisions"] == 0, f"{label}: untangle check of the export finds {report['collisions']} collisions")
    played = played_collisions(armature, fps)
    expect(played == 0, f"{label}: as Blender plays it (4 samples a frame), {played} collisions remain")
    name = armature.name
    bpy.ops.ed.undo()
    armature = bpy.data.objects[name]
    expect(keys(armature.animation_data.action) == original, f"{label}: undo did not restore the action")
    print(f"{label}: {len(added)} breakdown keys (channels), original keys kept, export free, undo restores")


scenarios = os.path.join(args.shared, "scenarios")
if not os.path.isdir(scenarios):
    print(f"skipped: {scenarios} is absent (the shared scenarios and models)")
    sys.exit(0)
names = sorted(n for n in os.listdir(scenarios) if n.endswith(".glb"))
expect(len(names) >= 5, f"only {len(names)} scenarios in {scenarios}")
for name in names:
    with open(os.path.join(scenarios, name[:-4] + ".json")) as f:
        solve_scenario(os.path.join(scenarios, name), json.load(f)["fps"])
with open(os.path.join(scenarios, names[0][:-4] + ".json")) as f:
    first_fps = json.load(f)["fps"]
first = os.path.join(scenarios, names[0])

# Repair of a baked action, with the learned policy, as a user of baked files would run it.
armature = load(os.path.join(args.shared, "models", "CesiumMan", "CesiumMan.glb"), 24)  # keyed at 24 fps
bpy.context.scene.untangle.policy = "learn"
expect_export_is_the_action(armature, "CesiumMan")
result = bpy.ops.untangle.repair()
print("CesiumMan:", bpy.context.scene.untangle.status)
expect(result == {"FINISHED"} and "free as exported" in bpy.context.scene.untangle.status,
       f"CesiumMan: Repair did not free the walk: {bpy.context.scene.untangle.status}")



def error_of(operator):
    """The message of an operator that must fail with a report (bpy.ops raises it as RuntimeError)."""
    try:
        result = operator()
    except RuntimeError as e:
        return str(e)
    failures.append(f"{operator} did not fail: {result}")
    return ""


# What the export cannot say as Blender plays it is refused by name, before anything runs:
# Euler keys (glTF interpolates them as quaternions), bones moved by constraints, a character
# with no mesh.
for mode in ("XYZ", "YZX"):
    armature = load(first, first_fps)
    as_euler(armature, mode)
    odd = 'a "quoted" \\ bone'  # its curves' paths escape the quotes and the backslash
    euler = next(b for b in armature.pose.bones if b.rotation_mode == mode)
    armature.data.bones[euler.name].name = odd
    message = error_of(bpy.ops.untangle.check)
    expect("Euler" in message and "key them as Quaternion" in message and odd in message, f"Euler ({mode}) keys: {message}")
armature = load(first, first_fps)
constrained = armature.pose.bones[-1]
constraint = constrained.constraints.new("COPY_ROTATION")
constraint.target, constraint.subtarget = armature, armature.pose.bones[0].name
message = error_of(bpy.ops.untangle.check)
expect("constraints" in message and constrained.name in message, f"a constrained bone: {message}")
constraint.mute = True  # a muted constraint moves nothing: accepted
expect(bpy.ops.untangle.check() == {"FINISHED"}, f"a muted constraint refused: {bpy.context.scene.untangle.status}")
constraint.keyframe_insert("mute", frame=0)  # keyed constraint settings move the bone: refused again
message = error_of(bpy.ops.untangle.check)
expect("constraints" in message, f"a keyed constraint: {message}")
armature = load(first, first_fps)
mesh = next(o for o in bpy.context.scene.objects if o.type == "MESH")
bpy.context.view_layer.objects.active = mesh
bpy.ops.object.mode_set(mode="EDIT")
bpy.context.view_layer.objects.active = armature
message = error_of(bpy.ops.untangle.check)
expect("Edit mode" in message and mesh.name in message, f"a mesh in Edit mode: {message}")
bpy.context.view_layer.objects.active = mesh
bpy.ops.object.mode_set(mode="OBJECT")
armature = load(first, first_fps)
for o in [o for o in bpy.context.scene.objects if o.type == "MESH"]:
    bpy.data.objects.remove(o)
message = error_of(bpy.ops.untangle.check)
expect("moves no mesh" in message, f"an armature without a mesh: {message}")
armature = load(first, first_fps)
for fc in list(armature.animation_data.action.fcurves):
    armature.animation_data.action.fcurves.remove(fc)
message = error_of(bpy.ops.untangle.check)
expect("keys no bone" in message, f"an action without keys: {message}")

# Only the active action is exported (not a fake-user copy, an NLA track or a stash); meshes
# that cannot be selected are exported all the same; Pose mode, the selection and the frame
# are as they were.
armature = load(first, first_fps)
scene = bpy.context.scene
action = armature.animation_data.action
other = action.copy()  # an older take of the whole clip, kept by a fake user
other.use_fake_user = True
bones = sorted({fc.data_path.split('"')[1] for fc in action.fcurves})
for fc in [fc for fc in action.fcurves if fc.data_path.split('"')[1] == bones[-1]]:
    action.fcurves.remove(fc)  # the active action no longer moves one of its bones
for o in scene.objects:
    if o.type == "MESH":
        o.hide_select = True
bpy.ops.object.mode_set(mode="POSE")
scene.frame_set(5)
expect(bpy.ops.untangle.check() == {"FINISHED"}, f"Check failed: {scene.untangle.status}")
with_other = scene.untangle.status
expect(bpy.context.active_object.mode == "POSE" and scene.frame_current == 5, "the mode or the frame changed")
expect(all(o.hide_select for o in scene.objects if o.type == "MESH"), "hide_select was not restored")
other.use_fake_user = False
bpy.data.actions.remove(other)
expect(bpy.ops.untangle.check() == {"FINISHED"}, f"Check failed: {scene.untangle.status}")
expect(with_other == scene.untangle.status, f"another action was exported with the active one: {with_other} "
       f"(alone: {scene.untangle.status})")
bpy.ops.object.mode_set(mode="OBJECT")
# Weight painting: the mesh active in Weight Paint, the armature in Pose mode beside it.
mesh = next(o for o in scene.objects if o.type == "MESH" and any(m.type == "ARMATURE" for m in o.modifiers))
bpy.context.view_layer.objects.active = armature
bpy.ops.object.mode_set(mode="POSE")
mesh.hide_select = False
bpy.context.view_layer.objects.active = mesh
bpy.ops.object.mode_set(mode="WEIGHT_PAINT")
roundtrip.export(bpy.context, armature, os.path.join(folder(), "painting.glb"))
expect(mesh.mode == "WEIGHT_PAINT" and armature.mode == "POSE" and bpy.context.view_layer.objects.active == mesh,
       f"weight painting not restored: mesh {mesh.mode}, armature {armature.mode}")
bpy.ops.object.mode_set(mode="OBJECT")
bpy.context.view_layer.objects.active = armature
bpy.ops.object.mode_set(mode="OBJECT")

# Errors reach the user as Blender reports naming the fault, never as a traceback.
armature = load(os.path.join(args.shared, "models", "CesiumMan", "CesiumMan.glb"), 24)
settings = bpy.context.scene.untangle
preferences = bpy.context.preferences.addons["untangle_blender"].preferences
preferences.executable = "/nonexistent/untangle"
message = error_of(bpy.ops.untangle.check)
expect("was not found" in message and "Traceback" not in message, f"a missing executable: {message}")
preferences.executable = scenarios
message = error_of(bpy.ops.untangle.check)
expect("is a folder" in message, f"a folder as the executable: {message}")
preferences.executable = os.path.abspath(args.untangle)
settings.policy, settings.policy_file = "file", "/nonexistent/policy.json"
message = error_of(bpy.ops.untangle.solve)
expect("does not exist" in message, f"a missing policy file: {message}")
bad = os.path.join(folder(), "policy.json")
with open(bad, "w") as f:
    f.write("{not json")
settings.policy_file = bad
message = error_of(bpy.ops.untangle.check)
expect("policy.json" in message and "Traceback" not in message, f"a policy file untangle refuses: {message}")
print("errors:", message)

print(f"{len(failures)} failures")
workspace.cleanup()
sys.exit(1 if failures else 0)
