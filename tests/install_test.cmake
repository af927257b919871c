# CTest script (CMakeLists.txt, test install_renders_a_frame): `cmake --install` into PREFIX,
# then the installed `terracut run` renders a frame with the shaders it finds next to itself
# (<prefix>/share/terracut/shaders), with TERRACUT_SHADER_DIR unset.
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${PREFIX}"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
foreach(f bin/terracut share/terracut/shaders/mesh.vert)
  if(NOT EXISTS "${PREFIX}/${f}")
    message(FATAL_ERROR "install: ${PREFIX}/${f} missing")
  endif()
endforeach()
execute_process(
  COMMAND "${CMAKE_COMMAND}" -E env --unset=TERRACUT_SHADER_DIR
          "${PREFIX}/bin/terracut" run "${SCENE}" --out "${PREFIX}/run"
          --set duration=0.02 --set render.enabled=true --set render.every=1
          --set render.width=160 --set render.height=90
  WORKING_DIRECTORY "${PREFIX}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "installed terracut run failed (${rc}):\n${out}\n${err}")
endif()
if(NOT EXISTS "${PREFIX}/run/frames/frame_00000.png")
  file(GLOB got "${PREFIX}/run/frames/*")
  message(FATAL_ERROR "installed terracut run wrote no frame_00000.png (got: ${got})")
endif()
