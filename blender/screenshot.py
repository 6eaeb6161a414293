# The README's picture of the add-on's panel: Blender's window (not headless: under Xvfb when
# there is no display), a shared scenario loaded and checked, the panel open, a screenshot.
# Blender's first-start splash is off when its user preferences say so (README, "Blender").
#   xvfb-run -s "-screen 0 1500x900x24" blender --enable-event-simulate --python blender/screenshot.py -- \
#       --addon build/blender/untangle_blender.zip --untangle build/cli/untangle \
#       --scene ../shared/scenarios/cesium_lotus.glb --fps 8 --out docs/blender-panel.png
import argparse
import os
import sys

import bpy

args = argparse.ArgumentParser()
for name in ("--addon", "--untangle", "--scene", "--out"):
    args.add_argument(name, required=True)
args.add_argument("--fps", type=int, default=30)
args = args.parse_args(sys.argv[sys.argv.index("--") + 1:])

bpy.ops.preferences.addon_install(filepath=os.path.abspath(args.addon), overwrite=True)
bpy.ops.preferences.addon_enable(module="untangle_blender")
bpy.context.preferences.addons["untangle_blender"].preferences.executable = os.path.abspath(args.untangle)
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
scene = bpy.context.scene
scene.render.fps = args.fps
bpy.ops.import_scene.gltf(filepath=os.path.abspath(args.scene))
armature = next(o for o in scene.objects if o.type == "ARMATURE")
bpy.context.view_layer.objects.active = armature
armature.select_set(True)
scene.frame_end = int(armature.animation_data.action.frame_range[1])


def areas(kind):
    return [a for a in bpy.context.window.screen.areas if a.type == kind]


def window_region(area):
    return next(r for r in area.regions if r.type == "WINDOW")


def open_tab():
    """Clicks the sidebar's untangle tab (Blender started with --enable-event-simulate)."""
    area = areas("VIEW_3D")[0]
    area.spaces[0].show_region_ui = True
    ui = next(r for r in area.regions if r.type == "UI")
    window = bpy.context.window
    # The tabs run down the region's right edge: Item, Tool, View, then untangle's, about 170
    # pixels below the top at Blender's default interface scale.
    x = ui.x + ui.width - 10
    y = ui.y + ui.height - 170
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
    return None


def check():
    for area in areas("VIEW_3D"):
        with bpy.context.temp_override(area=area, region=window_region(area)):
            bpy.ops.view3d.view_all()
            bpy.ops.untangle.check("INVOKE_DEFAULT")  # the modal path: progress while untangle runs
    return None


def shoot():
    if not scene.untangle.status:
        return 0.5  # untangle still running
    bpy.app.timers.register(take, first_interval=0.5)  # after the redraw the result asked for
    return None


def take():
    scene.frame_set(scene.untangle.collisions[len(scene.untangle.collisions) // 2].frame if scene.untangle.collisions else 1)
    for area in areas("DOPESHEET_EDITOR"):
        with bpy.context.temp_override(area=area, region=window_region(area)):
            bpy.ops.action.view_all()
    bpy.ops.screen.screenshot(filepath=os.path.abspath(args.out))
    print("wrote", args.out, "status:", scene.untangle.status)
    bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(open_tab, first_interval=0.5)
bpy.app.timers.register(check, first_interval=1.0)
bpy.app.timers.register(shoot, first_interval=3.0)
