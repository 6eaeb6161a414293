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
import traceback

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


def show_collisions(scene, report, fps):
    """Lists the colliding frames of a check report (made at `fps`) and marks them on the timeline."""
    frames = {}
    try:
        for sample in report.get("colliding", []):
            frame = math.floor(sample["time"] * fps + roundtrip.FRAME_TOLERANCE)  # times are stored as float
            pairs = frames.setdefault(frame, [])
            for pair in sample["pairs"]:
                name = " × ".join(str(limb) for limb in pair["limbs"])
                if name not in pairs:
                    pairs.append(name)
    except (KeyError, TypeError, ValueError) as e:
        raise runner.RunError(f"untangle's report lists its colliding samples in a form this add-on does not read ({e!r})") from None
    for marker in [m for m in scene.timeline_markers if m.name.startswith(MARKER_PREFIX)]:
        scene.timeline_markers.remove(marker)
    scene.untangle.collisions.clear()
    for frame, pairs in sorted(frames.items()):
        item = scene.untangle.collisions.add()
        item.frame, item.pairs = frame, ", ".join(pairs)
        scene.timeline_markers.new(MARKER_PREFIX + pairs[0] + (f" (+{len(pairs) - 1})" if len(pairs) > 1 else ""), frame=frame)
    return len(frames)


EXPECTED = (runner.RunError, roundtrip.RoundTripError, roundtrip.gltf_read.GltfError, OSError)


def message_of(error):
    """What the user reads: the message of an expected error; for any other, its type too, and the
    traceback on the console (a bug to report, never a traceback in the UI)."""
    if isinstance(error, EXPECTED):
        return str(error)
    traceback.print_exception(error)
    return f"internal error ({type(error).__name__}: {error}); the system console has the details"


_live = set()  # operators with a run going, closed when the add-on is disabled


def fingerprint(action):
    """The keys of an action (path, index, frame, value of every key): to see whether it changed."""
    return [(fc.data_path, fc.array_index, tuple(tuple(p.co) for p in fc.keyframe_points)) for fc in action.fcurves]


class UntangleOperator:
    """Check, Solve and Repair share this: export, run untangle (modal from the UI, with progress,
    Esc cancels; synchronous from scripts), write the result into the action, then check the
    action as exported again. What the run was started on (armature, action, scene, options) is
    kept: a result is written only there."""
    verb = ""
    running = False  # one run at a time (poll)

    @classmethod
    def poll(cls, context):
        if UntangleOperator.running:
            cls.poll_message_set("untangle is running")
            return False
        armature, problem = active_armature(context)
        if problem:
            cls.poll_message_set(problem)
        return armature is not None

    def _begin(self, context):
        armature, problem = active_armature(context)
        if problem:
            raise runner.RunError(problem)
        prefs = context.preferences.addons[__package__].preferences
        self._options = settings_options(context.scene)
        self._target = (context.scene.name, armature.name, armature.animation_data.action.name, context.scene.render.fps)
        self._keys = fingerprint(armature.animation_data.action)
        self._executable = runner.find_executable(bpy.path.abspath(prefs.executable))
        self._run = None
        self._verification = None
        self._applied = None
        self._timer = None
        UntangleOperator.running = True
        _live.add(self)
        self._start(context, self.verb)

    def _start(self, context, verb):
        run = runner.Run(self._executable, verb, self._options)
        if verb == "check" and self.verb != "check":
            self._verification = run
        else:
            self._run = run
        roundtrip.export(context, self._armature(context), run.sent)
        run.start()

    def _armature(self, context):
        """The armature the run was started on, still with that action in that scene at that frame
        rate; else an error."""
        scene, name, action, fps = self._target
        armature = bpy.data.objects.get(name)
        if context.scene.name != scene or context.scene.render.fps != fps or armature is None or armature.animation_data is None or \
                armature.animation_data.action is None or armature.animation_data.action.name != action:
            raise runner.RunError(f"the scene, its frame rate, {name} or its action {action} changed while untangle ran: "
                                  "nothing written")
        return armature

    def _step(self, context):
        """After a run ended: the next phase. Returns (level, message) when all is done, else None
        (the check of the result runs)."""
        scene = context.scene
        fps = self._options["fps"]
        if self._verification is not None:  # the check of the action as it now is
            left = self._verification.result()
            armature = self._armature(context)
            if fingerprint(armature.animation_data.action) != self._keys:
                return ("WARNING", "keys written, but the action changed while they were checked (undo?): check it again")
            show_collisions(scene, left, fps)
            a = self._applied
            what = (f"{a['added']} breakdown keys" if self.verb == "solve" else f"{a['changed']} keys changed, {a['added']} added") + \
                f" on {len(a['bones'])} bones"
            if left["collisions"] == 0:
                return ("INFO", f"{what}; the action is free as exported ({left['samples']} samples)")
            return ("WARNING", f"{what}; {left['collisions']} collisions remain (marked on the timeline)")
        report = self._run.result()
        armature = self._armature(context)
        if self.verb == "check":
            frames = show_collisions(scene, report, fps)
            n = report["collisions"]
            return ("INFO", f"no collision at {report['samples']} samples" if n == 0
                    else f"{n} collisions on {frames} frames (marked on the timeline)")
        if fingerprint(armature.animation_data.action) != self._keys:
            raise runner.RunError("the action was edited while untangle ran: nothing written (run it again)")
        key_type = "BREAKDOWN" if self.verb == "solve" else "KEYFRAME"
        self._applied = roundtrip.apply_keys(armature, fps, self._run.sent, self._run.received, key_type) \
            if os.path.exists(self._run.received) else {"added": 0, "changed": 0, "bones": []}
        self._keys = fingerprint(armature.animation_data.action)
        try:
            self._start(context, "check")
        except Exception as e:  # the keys are written: a warning, and the operator still finishes (undo)
            return ("WARNING", f"{self._written()}, but the check after them failed: {message_of(e)}")
        return None

    def _written(self):
        a = self._applied
        return "keys written" if a and (a["added"] or a["changed"]) else "no key written"

    def _close(self, context):
        try:
            if self._timer is not None:
                context.window_manager.event_timer_remove(self._timer)
                self._timer = None
            context.window_manager.progress_end()
            if context.workspace:
                context.workspace.status_text_set(None)
        finally:
            for run in (self._run, self._verification):
                if run is not None:
                    run.close()
            self._run = self._verification = None
            _live.discard(self)
            UntangleOperator.running = False

    def _report(self, context, level, message):
        context.scene.untangle.status = message
        self.report({level}, f"untangle {self.verb}: {message}")
        for window in context.window_manager.windows:  # the panel and the timeline show the result now
            for area in window.screen.areas:
                area.tag_redraw()

    def _current(self):
        return self._verification if self._verification is not None else self._run

    def _advance(self, context):
        """One finished run handled: (level, message) when done, else None. Once the keys are
        written, a failure is a warning: the operator still finishes (its undo step holds them)."""
        if self._verification is None:
            return self._step(context)
        try:
            return self._step(context)
        except Exception as e:
            return ("WARNING", f"{self._written()}, but the check after them failed: {message_of(e)}")

    def execute(self, context):
        self._timer = None
        self._run = self._verification = None
        try:
            context.window_manager.progress_begin(0, 3)
            self._begin(context)
            done = None
            while done is None:
                self._current().wait()
                context.window_manager.progress_update(2 if self._verification is None else 3)
                done = self._advance(context)
            self._report(context, *done)
            return {"FINISHED"}
        except Exception as e:
            self._report(context, "ERROR", message_of(e))
            return {"CANCELLED"}
        finally:
            self._close(context)

    def invoke(self, context, event):
        self._timer = None
        self._run = self._verification = None
        try:
            self._begin(context)
        except Exception as e:
            self._report(context, "ERROR", message_of(e))
            self._close(context)
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._report(context, "WARNING", "cancelled" if self._verification is None else
                         "cancelled while checking the result (the keys are written)")
            written = self._verification is not None
            self._close(context)
            return {"FINISHED"} if written else {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        run = self._current()
        if run.poll() is None:
            seconds = run.elapsed()
            context.window_manager.progress_update(int(100 * (1 - 1 / (1 + seconds / 5))))
            phase = "checking the result" if self._verification is not None else "running"
            if context.workspace:
                context.workspace.status_text_set(f"untangle {self.verb}: {phase}, {seconds:.1f} s (Esc cancels)")
            return {"RUNNING_MODAL"}
        try:
            done = self._advance(context)
        except Exception as e:
            self._report(context, "ERROR", message_of(e))
            self._close(context)
            return {"CANCELLED"}
        if done is None:
            return {"RUNNING_MODAL"}  # the check of the result runs
        self._report(context, *done)
        self._close(context)
        return {"FINISHED"}

    def cancel(self, context):  # Blender ends the modal run (a new file, quitting)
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
    UntangleOperator.running = False
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.untangle = bpy.props.PointerProperty(type=UntangleSettings)
    roundtrip.numpy_problem()  # np.bool back for Blender's own glTF importer, when numpy lacks it


def unregister():
    for operator in list(_live):  # a run going: its process and files end with it
        operator._close(bpy.context)
    del bpy.types.Scene.untangle
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
