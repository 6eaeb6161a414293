# The Blender add-on (blender/untangle_blender), headless in Debian's Blender 3.4:
#   blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py -- \
#       --addon build/blender/untangle_blender.zip --untangle build/cli/untangle --shared ../shared
# On every scenario of ../shared/scenarios, imported with Blender's own importer: an export of the
# action read back equals the action (the round trip's conventions); Check finds and marks the
# collisions; Solve adds BREAKDOWN keys and leaves every original key as it was; `untangle check`
# on an export of the result finds no collision at 4 substeps, and its rotations are those untangle
# wrote; undo restores the action. The same with the bones in an Euler rotation mode. Then
# Repair on a baked clip (CesiumMan's walk, a key on every frame) frees it the same way.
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
    path = os.path.join(tempfile.mkdtemp(), "export.glb")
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
    report = os.path.join(tempfile.mkdtemp(), "check.json")
    code = subprocess.call([args.untangle, "check", path, "--animation", "0", "--fps", str(fps), "--substeps", "4", "-o", report],
                           stdout=subprocess.DEVNULL)
    with open(report) as f:
        return code, json.load(f)


def untangle_check(armature, fps):
    """`untangle check` at 4 substeps on an export of the action: (exit code, report)."""
    path = os.path.join(tempfile.mkdtemp(), "result.glb")
    roundtrip.export(bpy.context, armature, path)
    return collisions_of(path, fps)


def untangle_solve(armature, fps):
    """What `untangle solve` itself writes for an export of the action (the add-on's options at
    their defaults): the rotation keys of its output (gltf_read.rotation_keys)."""
    folder = tempfile.mkdtemp()
    sent, received = os.path.join(folder, "sent.glb"), os.path.join(folder, "solved.glb")
    roundtrip.export(bpy.context, armature, sent)
    subprocess.call([args.untangle, "solve", sent, "--animation", "0", "--fps", repr(float(fps)), "--substeps", "4",
                     "--backend", "mesh", "--skin", "0.0", "-o", received], stdout=subprocess.DEVNULL)
    return gltf_read.rotation_keys(received)


def expect_rotations_as_untangle_wrote(armature, wrote, label):
    """Each rotation key untangle wrote is, in an export of the action, a key at the same time
    with the same rotation: the keys read back mean in Blender what they meant in the file."""
    path = os.path.join(tempfile.mkdtemp(), "after.glb")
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


def solve_scenario(glb, fps, mode="QUATERNION"):
    label = os.path.basename(glb) + ("" if mode == "QUATERNION" else f" ({mode} Euler)")
    armature = load(glb, fps)
    if mode != "QUATERNION":
        as_euler(armature, mode)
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
    if mode != "QUATERNION":
        expect(all(".rotation_euler" in channel[0] for channel, _ in added), f"{label}: keys added outside the Euler curves")
    expect_rotations_as_untangle_wrote(armature, wrote, label)
    code, report = untangle_check(armature, fps)
    expect(code == 0 and report["collisions"] == 0, f"{label}: untangle check of the export finds {report['collisions']} collisions")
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
# Bones in the XYZ Euler rotation mode get Euler keys (the same rotations).
with open(os.path.join(scenarios, names[0][:-4] + ".json")) as f:
    first_fps = json.load(f)["fps"]
solve_scenario(os.path.join(scenarios, names[0]), first_fps, "XYZ")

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


# Errors reach the user as Blender reports naming the fault, never as a traceback.
armature = load(os.path.join(scenarios, names[0]), first_fps)  # keys in an order the exporter misreads
as_euler(armature, "YZX")
message = error_of(bpy.ops.untangle.solve)
expect("(YZX)" in message and "Quaternion or XYZ Euler" in message, f"a YZX Euler bone: {message}")
armature = load(os.path.join(args.shared, "models", "CesiumMan", "CesiumMan.glb"), 24)
settings = bpy.context.scene.untangle
preferences = bpy.context.preferences.addons["untangle_blender"].preferences
preferences.executable = "/nonexistent/untangle"
message = error_of(bpy.ops.untangle.check)
expect("was not found" in message and "Traceback" not in message, f"a missing executable: {message}")
preferences.executable = os.path.abspath(args.untangle)
settings.policy, settings.policy_file = "file", "/nonexistent/policy.json"
message = error_of(bpy.ops.untangle.solve)
expect("does not exist" in message, f"a missing policy file: {message}")
bad = os.path.join(tempfile.mkdtemp(), "policy.json")
with open(bad, "w") as f:
    f.write("{not json")
settings.policy_file = bad
message = error_of(bpy.ops.untangle.check)
expect("policy.json" in message and "Traceback" not in message, f"a policy file untangle refuses: {message}")
print("errors:", message)

print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)
