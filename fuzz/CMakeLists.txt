# libFuzzer harnesses (fuzz/harnesses.h): configure a separate tree with clang and
# -DTERRACUT_FUZZ=ON (tools/fuzz.sh does), build the fuzz_* targets only. The loaders they
# exercise are compiled here again, instrumented for coverage and with ASan and UBSan; the
# rest of the project is not needed.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TERRACUT_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(TERRACUT_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all)
add_library(terracut_fuzz_loaders STATIC
  ${PROJECT_SOURCE_DIR}/src/core/types.cpp
  ${PROJECT_SOURCE_DIR}/src/core/file_write.cpp
  ${PROJECT_SOURCE_DIR}/src/core/file_read.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/scene.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/schema.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/schema_table.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/scene_values.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/json_text_check.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/obj_loader.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/terrain.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/mesh_sdf.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/mesh_validity.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/sparse_grid.cpp
  ${PROJECT_SOURCE_DIR}/src/render/image.cpp)
target_include_directories(terracut_fuzz_loaders PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_options(terracut_fuzz_loaders PRIVATE ${TERRACUT_FUZZ_FLAGS} -fsanitize=fuzzer-no-link)
target_link_libraries(terracut_fuzz_loaders PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::STB)
foreach(name scene_loader set_parser obj_loader pgm_loader)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE ${TERRACUT_FUZZ_FLAGS} -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE terracut_fuzz_loaders)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
endforeach()
