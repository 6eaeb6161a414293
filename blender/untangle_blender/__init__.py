# untangle inside Blender: Check, Solve and Repair the active armature's action with the untangle
# executable, on a glTF exported by Blender's own exporter, the result read back as keyframes.
# See blender/README.md.
bl_info = {
    "name": "untangle",
    "author": "the untangle authors",
    "version": (1, 0, 0),
    "blender": (3, 4, 0),
    "location": "3D View > Sidebar > untangle",
    "description": "Find where limbs pass through each other and add the in-between keys that take them around",
    "category": "Animation",
}

import math
import os
import textwrap

import bpy

from . import roundtrip, runner

MARKER_PREFIX = "untangle: "


class UntanglePreferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    executable: bpy.props.StringProperty(
        name="untangle executable", subtype="FILE_PATH", default="untangle",
        description="Path of the untangle program, or its name on PATH")

    def draw(self, context):
        self.layout.prop(self, "executable")


class UntangleCollision(bpy.types.PropertyGroup):
    frame: bpy.props.IntProperty()
    pairs: bpy.props.StringProperty()


class UntangleSettings(bpy.types.PropertyGroup):
    substeps: bpy.props.IntProperty(name="Substeps", default=4, min=1, max=1000,
                                    description="Detection samples per frame (at the scene's frame rate)")
    backend: bpy.props.EnumProperty(name="Backend", default="mesh", items=[
        ("mesh", "Mesh", "The exact triangle surfaces (default)"),
        ("capsule", "Capsule", "One capsule per limb: fast and approximate"),
        ("reference", "Reference", "Every triangle pair, exact: slow, the oracle")])
    skin: bpy.props.FloatProperty(name="Skin", default=0.0, min=0.0, unit="LENGTH", precision=4,
                                  description="Skin offset: contacts shallower than about twice this are not collisions")
    policy: bpy.props.EnumProperty(name="Pairs", default="default", items=[
        ("default", "Default", "Every limb pair but neighbours"),
        ("learn", "Learn", "Learn the pairs not worth checking from the character, as `untangle policy` does"),
        ("file", "Policy file", "A policy JSON written by `untangle policy`")])
    policy_file: bpy.props.StringProperty(name="Policy file", subtype="FILE_PATH")
    collisions: bpy.props.CollectionProperty(type=UntangleCollision)
    status: bpy.props.StringProperty()


def settings_options(scene):
    s = scene.untangle
    policy = {"default": "", "learn": "learn", "file": bpy.path.abspath(s.policy_file)}[s.policy]
    if s.policy == "file" and not os.path.isfile(policy):
        raise runner.RunError(f"the policy file '{s.policy_file}' does not exist")
    return {"fps": scene.render.fps, "substeps": s.substeps, "backend": s.backend, "skin": s.skin, "policy": policy}


def active_armature(context):
    o = context.active_object
    if o is None or o.type != "ARMATURE":
        return None, "select an armature"
    if o.animation_data is None or o.animation_data.action is None:
        return None, f"{o.name} has no action"
    return o, None


def show_collisions(scene, report):
    """Lists the colliding frames of a check report and marks them on the timeline."""
    for marker in [m for m in scene.timeline_markers if m.name.startswith(MARKER_PREFIX)]:
        scene.timeline_markers.remove(marker)
    scene.untangle.collisions.clear()
    fps = scene.render.fps
    frames = {}
    for sample in report.get("colliding", []):
        frame = math.floor(sample["time"] * fps + 1e-6)
        pairs = frames.setdefault(frame, [])
        for pair in sample["pairs"]:
            name = " × ".join(pair["limbs"])
            if name not in pairs:
                pairs.append(name)
    for frame, pairs in sorted(frames.items()):
        item = scene.untangle.collisions.add()
        item.frame, item.pairs = frame, ", ".join(pairs)
        scene.timeline_markers.new(MARKER_PREFIX + pairs[0] + (f" (+{len(pairs) - 1})" if len(pairs) > 1 else ""), frame=frame)
    return len(frames)


class UntangleOperator:
    """Check, Solve and Repair share this: export, run (modal from the UI: progress shown while
    untangle runs; synchronous from scripts), read the result back, report."""
    verb = ""
    _run = None
    _timer = None

    @classmethod
    def poll(cls, context):
        armature, problem = active_armature(context)
        if problem:
            cls.poll_message_set(problem)
        return armature is not None

    def _start(self, context):
        armature, problem = active_armature(context)
        if problem:
            raise runner.RunError(problem)
        prefs = context.preferences.addons[__package__].preferences
        options = settings_options(context.scene)
        self._armature_name = armature.name
        self._options = options
        self._run = runner.Run(runner.find_executable(prefs.executable), self.verb, options)
        roundtrip.export(context, armature, self._run.sent)
        self._run.start()

    def _finish(self, context):
        scene = context.scene
        armature = bpy.data.objects[self._armature_name]
        report = self._run.result()
        if self.verb == "check":
            frames = show_collisions(scene, report)
            n = report.get("collisions", 0)
            return ("INFO", f"no collision at {report['samples']} samples" if n == 0
                    else f"{n} collisions on {frames} frames (marked on the timeline)")
        key_type = "BREAKDOWN" if self.verb == "solve" else "KEYFRAME"
        applied = roundtrip.apply_keys(scene, armature, self._run.sent, self._run.received, key_type) \
            if os.path.exists(self._run.received) else {"added": 0, "changed": 0, "bones": []}
        left = self._verify(context, armature)
        show_collisions(scene, left)
        what = (f"{applied['added']} breakdown keys" if self.verb == "solve"
                else f"{applied['changed']} keys changed, {applied['added']} added") + f" on {len(applied['bones'])} bones"
        if left["collisions"] == 0:
            return ("INFO", f"{what}; the action is free as exported ({left['samples']} samples)")
        return ("WARNING", f"{what}; {left['collisions']} collisions remain (marked on the timeline)")

    def _verify(self, context, armature):
        """untangle check on an export of the action as it now is: what any glTF viewer will play."""
        check = runner.Run(self._run.args[0], "check", self._options)
        try:
            roundtrip.export(context, armature, check.sent)
            check.start()
            check.wait()
            return check.result()
        finally:
            check.close()

    def _close(self, context):
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        context.window_manager.progress_end()
        if context.workspace:
            context.workspace.status_text_set(None)
        if self._run is not None:
            self._run.close()
            self._run = None

    def _report(self, context, level, message):
        context.scene.untangle.status = message
        self.report({level}, f"untangle {self.verb}: {message}")
        for window in context.window_manager.windows:  # the panel and the timeline show the result now
            for area in window.screen.areas:
                area.tag_redraw()

    def execute(self, context):
        try:
            context.window_manager.progress_begin(0, 3)
            self._start(context)
            context.window_manager.progress_update(1)
            self._run.wait()
            context.window_manager.progress_update(2)
            self._report(context, *self._finish(context))
            return {"FINISHED"}
        except (runner.RunError, roundtrip.RoundTripError, roundtrip.gltf_read.GltfError, OSError) as e:
            self._report(context, "ERROR", str(e))
            return {"CANCELLED"}
        finally:
            self._close(context)

    def invoke(self, context, event):
        try:
            self._start(context)
        except (runner.RunError, roundtrip.RoundTripError, OSError) as e:
            self._report(context, "ERROR", str(e))
            self._close(context)
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._report(context, "WARNING", "cancelled")
            self._close(context)
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if self._run.poll() is None:
            seconds = self._run.elapsed()
            context.window_manager.progress_update(int(100 * (1 - 1 / (1 + seconds / 5))))
            context.workspace.status_text_set(f"untangle {self.verb}: running, {seconds:.1f} s (Esc cancels)")
            return {"RUNNING_MODAL"}
        try:
            self._report(context, *self._finish(context))
            return {"FINISHED"}
        except (runner.RunError, roundtrip.RoundTripError, roundtrip.gltf_read.GltfError, OSError) as e:
            self._report(context, "ERROR", str(e))
            return {"CANCELLED"}
        finally:
            self._close(context)


class UNTANGLE_OT_check(UntangleOperator, bpy.types.Operator):
    """List the frames where limbs collide and mark them on the timeline"""
    bl_idname = "untangle.check"
    bl_label = "Check"
    bl_options = {"REGISTER", "UNDO"}
    verb = "check"


class UNTANGLE_OT_solve(UntangleOperator, bpy.types.Operator):
    """Add breakdown keys that take the limbs around each other (your keys stay as they are)"""
    bl_idname = "untangle.solve"
    bl_label = "Solve"
    bl_options = {"REGISTER", "UNDO"}
    verb = "solve"


class UNTANGLE_OT_repair(UntangleOperator, bpy.types.Operator):
    """Baked actions (a key on every frame): a small smooth correction over each colliding period"""
    bl_idname = "untangle.repair"
    bl_label = "Repair"
    bl_options = {"REGISTER", "UNDO"}
    verb = "repair"


class UNTANGLE_PT_panel(bpy.types.Panel):
    bl_label = "untangle"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "untangle"

    def draw(self, context):
        layout = self.layout
        s = context.scene.untangle
        armature, problem = active_armature(context)
        if armature:
            layout.label(text=armature.name, icon="ARMATURE_DATA")
            layout.label(text=armature.animation_data.action.name, icon="ACTION")
        else:
            layout.label(text=problem, icon="INFO")
        col = layout.column(align=True)
        col.label(text=f"{context.scene.render.fps} fps (the scene's)")
        col.prop(s, "substeps")
        col.prop(s, "backend")
        col.prop(s, "skin")
        col.prop(s, "policy")
        if s.policy == "file":
            col.prop(s, "policy_file", text="")
        row = layout.row(align=True)
        row.operator("untangle.check", icon="VIEWZOOM")
        row.operator("untangle.solve", icon="KEYTYPE_BREAKDOWN_VEC")
        row.operator("untangle.repair", icon="MODIFIER")
        if s.status:
            col = layout.column(align=True)
            for line in textwrap.wrap(s.status, 30):
                col.label(text=line)
        col = layout.column(align=True)
        for item in s.collisions[:8]:
            col.label(text=f"frame {item.frame}", icon="ERROR")
            for pair in item.pairs.split(", "):
                col.label(text="    " + pair)
        if len(s.collisions) > 8:
            col.label(text=f"… and {len(s.collisions) - 8} more frames")


classes = (UntanglePreferences, UntangleCollision, UntangleSettings, UNTANGLE_OT_check, UNTANGLE_OT_solve,
           UNTANGLE_OT_repair, UNTANGLE_PT_panel)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.untangle = bpy.props.PointerProperty(type=UntangleSettings)
    roundtrip.numpy_problem()  # np.bool back for Blender's own glTF importer, when numpy lacks it


def unregister():
    del bpy.types.Scene.untangle
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
