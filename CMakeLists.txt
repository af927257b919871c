cmake_minimum_required(VERSION 3.25)
project(terracut VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the physics and the benchmarks are meant to be measured optimised.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(doctest CONFIG REQUIRED)
# Bullet's own CONFIG file is broken on Debian (TOOLCHAIN.md): use pkg-config.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

set(TERRACUT_WARNINGS -Wall -Wextra)

# ---- core library: every model, no OpenGL -----------------------------------
file(GLOB_RECURSE TERRACUT_CORE_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/src/core/*.cpp
  ${PROJECT_SOURCE_DIR}/src/levelset/*.cpp
  ${PROJECT_SOURCE_DIR}/src/cutting/*.cpp
  ${PROJECT_SOURCE_DIR}/src/mesh/*.cpp
  ${PROJECT_SOURCE_DIR}/src/particles/*.cpp
  ${PROJECT_SOURCE_DIR}/src/scene/*.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/*.cpp
  ${PROJECT_SOURCE_DIR}/src/batch/*.cpp)
add_library(terracut_core STATIC ${TERRACUT_CORE_SOURCES})
target_include_directories(terracut_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_options(terracut_core PRIVATE ${TERRACUT_WARNINGS})
target_compile_definitions(terracut_core PUBLIC TERRACUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Bullet headers are not ours: include them as system headers so their warnings stay out.
target_include_directories(terracut_core SYSTEM PUBLIC ${BULLET_INCLUDE_DIRS})
target_link_libraries(terracut_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  ${BULLET_LINK_LIBRARIES} PkgConfig::STB)

# ---- render library: OSMesa, shaders, PNG ------------------------------------
file(GLOB_RECURSE TERRACUT_RENDER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/render/*.cpp)
add_library(terracut_render STATIC ${TERRACUT_RENDER_SOURCES})
target_compile_options(terracut_render PRIVATE ${TERRACUT_WARNINGS})
target_compile_definitions(terracut_render PUBLIC TERRACUT_SHADER_DIR="${PROJECT_SOURCE_DIR}/shaders")
target_link_libraries(terracut_render PUBLIC terracut_core PkgConfig::OSMESA PkgConfig::STB)

# ---- the command --------------------------------------------------------------
file(GLOB_RECURSE TERRACUT_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/app/*.cpp)
add_executable(terracut ${TERRACUT_APP_SOURCES})
target_compile_options(terracut PRIVATE ${TERRACUT_WARNINGS})
target_link_libraries(terracut PRIVATE terracut_core terracut_render)

# ---- benchmarks (not tests: they report figures) --------------------------------
file(GLOB TERRACUT_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
foreach(src ${TERRACUT_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${TERRACUT_WARNINGS})
  target_link_libraries(${name} PRIVATE terracut_core terracut_render)
endforeach()

# ---- tests: one doctest executable per tests/<module>/ -------------------------
enable_testing()
include(doctest)
file(GLOB TERRACUT_TEST_DIRS LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/tests/*)
foreach(dir ${TERRACUT_TEST_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS ${dir}/*.cpp)
    if(test_sources)
      add_executable(test_${module} ${PROJECT_SOURCE_DIR}/tests/test_main.cpp ${test_sources})
      target_compile_options(test_${module} PRIVATE ${TERRACUT_WARNINGS})
      target_include_directories(test_${module} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
      target_link_libraries(test_${module} PRIVATE terracut_core terracut_render doctest::doctest)
      target_compile_definitions(test_${module} PRIVATE
        TERRACUT_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
        TERRACUT_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/tests/reference"
        TERRACUT_BINARY="$<TARGET_FILE:terracut>")
      add_dependencies(test_${module} terracut)
      # Exit code 77: a test that cannot run here (the local Slurm) reports itself skipped.
      doctest_discover_tests(test_${module} WORKING_DIRECTORY ${PROJECT_BINARY_DIR} PROPERTIES SKIP_RETURN_CODE 77)
    endif()
  endif()
endforeach()
