# The Blender add-on (blender/untangle_blender) as the one zip Blender installs
# (Edit > Preferences > Add-ons > Install...): build/blender/untangle_blender.zip. Fixed file
# times, so that the same sources give the same zip.
set(UNTANGLE_ADDON_FILES
  untangle_blender/__init__.py
  untangle_blender/gltf_read.py
  untangle_blender/roundtrip.py
  untangle_blender/runner.py)
set(UNTANGLE_ADDON_ZIP ${CMAKE_CURRENT_BINARY_DIR}/untangle_blender.zip)
add_custom_command(
  OUTPUT ${UNTANGLE_ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND} -E tar cf ${UNTANGLE_ADDON_ZIP} --format=zip "--mtime=2026-01-01 00:00:00 UTC" ${UNTANGLE_ADDON_FILES}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS ${UNTANGLE_ADDON_FILES}
  COMMENT "Zipping the Blender add-on")
add_custom_target(untangle_blender_addon ALL DEPENDS ${UNTANGLE_ADDON_ZIP})
set(UNTANGLE_ADDON_ZIP ${UNTANGLE_ADDON_ZIP} PARENT_SCOPE)
