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

option(TERRACUT_BUILD_BENCH "Build the benchmarks in bench/ (figures, not tests)" ON)
option(TERRACUT_BUILD_TESTS "Build the doctest executables in tests/ and register them with CTest" ON)

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
# Bullet's own CONFIG file is broken on Debian (BulletConfig.cmake gives include and library
# paths relative to an unset root and lists a BulletInverseDynamics library the package does
# not ship): use Bullet's pkg-config file instead.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

set(TERRACUT_WARNINGS -Wall -Wextra)
include(${PROJECT_SOURCE_DIR}/cmake/Sanitize.cmake)  # -DTERRACUT_SANITIZE=address,undefined
option(TERRACUT_FUZZ "Build the libFuzzer harnesses of fuzz/ (clang only)" OFF)
if(TERRACUT_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- libraries: one per module of src/ -------------------------------------------------
# Sources are listed explicitly (no globs): a new .cpp goes into its module's list below.
# The link dependencies encode the layering (README "Layout"):
#   core <- levelset <- mesh <- cutting <- particles     (the models; no OpenGL, no scene)
#   levelset, mesh <- render                              (draws primitives; no model links it)
#   cutting, levelset <- scene                            (composes the models' settings)
#   scene, particles <- sim <- app (the terracut executable, with render)
# terracut_check_layering() at the end fails the configure step if a model target reaches
# scene, sim or render through its link closure.
function(terracut_library name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS")
  add_library(terracut_${name} STATIC ${ARG_SOURCES})
  target_compile_options(terracut_${name} PRIVATE ${TERRACUT_WARNINGS})
  target_link_libraries(terracut_${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
endfunction()

terracut_library(core
  SOURCES src/core/types.cpp src/core/stopwatch.cpp src/core/lanes.cpp src/core/exp_no_errno.cpp
    src/core/file_write.cpp src/core/file_read.cpp
  PUBLIC_LIBS Eigen3::Eigen Threads::Threads
  PRIVATE_LIBS ${CMAKE_DL_LIBS})
target_include_directories(terracut_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)

terracut_library(levelset
  SOURCES
    src/levelset/carve.cpp
    src/levelset/mesh_sdf.cpp
    src/levelset/mesh_validity.cpp
    src/levelset/obj_loader.cpp
    src/levelset/sparse_grid.cpp
    src/levelset/terrain.cpp
    src/levelset/tool_shape.cpp
    src/levelset/volume.cpp
    src/levelset/volume_tracker.cpp
  PUBLIC_LIBS terracut_core
  PRIVATE_LIBS PkgConfig::STB Threads::Threads)

terracut_library(mesh
  SOURCES src/mesh/chunked_mesher.cpp src/mesh/marching_cubes.cpp
  PUBLIC_LIBS terracut_levelset)

terracut_library(cutting
  SOURCES
    src/cutting/cutting_model.cpp
    src/cutting/fee.cpp
    src/cutting/slicing.cpp
    src/cutting/slope_estimation.cpp
  PUBLIC_LIBS terracut_levelset terracut_mesh)

# The step's hot kernels at -O3 in Release builds (docs/performance.md, "-O3 for the step's
# kernels": the paper scope 4-6 % shorter, the logs byte-identical). Not the whole project:
# at -O3 g++ 12 warns falsely in libstdc++'s string code (-Wrestrict) and Eigen's copies.
set_source_files_properties(src/levelset/carve.cpp src/cutting/cutting_model.cpp src/cutting/fee.cpp
  src/cutting/slicing.cpp src/cutting/slope_estimation.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release>:-O3>")

terracut_library(particles
  SOURCES
    src/particles/collision_mesh.cpp
    src/particles/merge.cpp
    src/particles/particle_system.cpp
    src/particles/spawn.cpp
    src/particles/surcharge.cpp
  PUBLIC_LIBS terracut_cutting terracut_mesh terracut_levelset ${BULLET_LINK_LIBRARIES})
# Bullet headers are not ours: include them as system headers so their warnings stay out.
target_include_directories(terracut_particles SYSTEM PUBLIC ${BULLET_INCLUDE_DIRS})

terracut_library(scene
  SOURCES
    src/scene/json_text_check.cpp
    src/scene/motion.cpp
    src/scene/scene.cpp
    src/scene/schema.cpp
    src/scene/schema_table.cpp
    src/scene/scene_values.cpp
  PUBLIC_LIBS terracut_cutting terracut_levelset nlohmann_json::nlohmann_json)

terracut_library(sim
  SOURCES
    src/sim/dynamic_tool.cpp
    src/sim/memory_estimate.cpp
    src/sim/scene_setup.cpp
    src/sim/simulation.cpp
    src/sim/step_log.cpp
    src/sim/step_record.cpp
    src/sim/timing.cpp
  PUBLIC_LIBS terracut_scene terracut_particles terracut_cutting terracut_mesh
    terracut_levelset nlohmann_json::nlohmann_json)

terracut_library(batch
  SOURCES
    src/batch/manifest.cpp
    src/batch/plan.cpp
    src/batch/pool.cpp
    src/batch/process.cpp
    src/batch/run_id.cpp
    src/batch/slurm.cpp
    src/batch/study.cpp
  PUBLIC_LIBS terracut_scene nlohmann_json::nlohmann_json)

terracut_library(render
  SOURCES
    src/render/frame_scene.cpp
    src/render/icosphere.cpp
    src/render/image.cpp
    src/render/image_compare.cpp
    src/render/reference_check.cpp
    src/render/renderer.cpp
    src/render/shader_program.cpp
  PUBLIC_LIBS terracut_mesh terracut_levelset PkgConfig::OSMESA PkgConfig::STB
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

# Shaders are read at run time (render/renderer.h, defaultShaderDir()): from
# <exe dir>/../share/terracut/shaders in an install, from <build>/shaders in the build tree
# (copied there at build time, so edits to shaders/ reach the next build), or from
# $TERRACUT_SHADER_DIR.
set(TERRACUT_SHADERS
  background.frag background.vert line.frag line.vert mesh.frag mesh.vert sphere.vert)
set(shader_copies)
foreach(s ${TERRACUT_SHADERS})
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/shaders/${s}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PROJECT_SOURCE_DIR}/shaders/${s}
            ${PROJECT_BINARY_DIR}/shaders/${s}
    DEPENDS ${PROJECT_SOURCE_DIR}/shaders/${s})
  list(APPEND shader_copies ${PROJECT_BINARY_DIR}/shaders/${s})
endforeach()
add_custom_target(terracut_shaders ALL DEPENDS ${shader_copies})
add_dependencies(terracut_render terracut_shaders)

# ---- the command --------------------------------------------------------------------------
add_executable(terracut
  src/app/cli_support.cpp
  src/app/cmd_batch.cpp
  src/app/cmd_compare.cpp
  src/app/cmd_fee.cpp
  src/app/cmd_keys.cpp
  src/app/cmd_run.cpp
  src/app/cmd_study.cpp
  src/app/frame_writer.cpp
  src/app/main.cpp
  src/app/output_dir.cpp)
target_compile_options(terracut PRIVATE ${TERRACUT_WARNINGS})
target_link_libraries(terracut PRIVATE terracut_sim terracut_batch terracut_render)

install(TARGETS terracut RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY shaders/ DESTINATION ${CMAKE_INSTALL_DATADIR}/terracut/shaders)
# The study's figure script, found next to the executable like the shaders (batch/study.h).
configure_file(tools/plot_study.py ${PROJECT_BINARY_DIR}/plot_study.py COPYONLY)
install(FILES tools/plot_study.py DESTINATION ${CMAKE_INSTALL_DATADIR}/terracut)

# ---- layering check -------------------------------------------------------------------------
# The transitive link closure of a target (terracut_* targets only).
function(terracut_link_closure target out)
  set(seen)
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t} OR t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(libs ${t} LINK_LIBRARIES)
    if(libs)
      foreach(l ${libs})
        if(l MATCHES "^terracut_")
          list(APPEND todo ${l})
        endif()
      endforeach()
    endif()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

function(terracut_check_layering)
  foreach(model core levelset mesh cutting particles)
    terracut_link_closure(terracut_${model} closure)
    foreach(forbidden terracut_scene terracut_sim terracut_render terracut)
      if(forbidden IN_LIST closure)
        message(FATAL_ERROR "layering: terracut_${model} links ${forbidden} (models must not "
                            "depend on scene, sim, render or the app)")
      endif()
    endforeach()
  endforeach()
  terracut_link_closure(terracut_render closure)
  foreach(forbidden terracut_cutting terracut_particles terracut_scene terracut_sim)
    if(forbidden IN_LIST closure)
      message(FATAL_ERROR "layering: terracut_render links ${forbidden} (the renderer draws primitives)")
    endif()
  endforeach()
endfunction()
terracut_check_layering()

# ---- benchmarks (not tests: they report figures) ----------------------------------------------
if(TERRACUT_BUILD_BENCH)
  function(terracut_bench name)
    add_executable(${name} bench/${name}.cpp)
    target_compile_options(${name} PRIVATE ${TERRACUT_WARNINGS})
    target_link_libraries(${name} PRIVATE ${ARGN})
  endfunction()
  terracut_bench(bench_carve terracut_levelset)
  target_include_directories(bench_carve PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  terracut_bench(bench_cutting terracut_cutting)
  target_include_directories(bench_cutting PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  terracut_bench(bench_fee terracut_cutting)
  terracut_bench(bench_slope_ramps terracut_cutting)
  terracut_bench(bench_rolled_plates terracut_cutting)
  terracut_bench(bench_mesh terracut_mesh)
  terracut_bench(bench_particles terracut_particles)
  terracut_bench(bench_render terracut_render)
  terracut_bench(bench_site terracut_sim)
endif()

# ---- tests: one doctest executable per tests/<module>/ ---------------------------------------
# Sources listed explicitly; each executable links only the module it tests (and what that
# module links). TERRACUT_SOURCE_DIR and the other paths are defined for the tests only.
if(TERRACUT_BUILD_TESTS)
  enable_testing()
  find_package(doctest CONFIG REQUIRED)
  include(doctest)
  add_library(terracut_test_main OBJECT tests/test_main.cpp)
  target_link_libraries(terracut_test_main PUBLIC doctest::doctest)

  # terracut_test(<module> SOURCES <files in tests/<module>/> LIBS <targets> [USES_BINARY])
  function(terracut_test module)
    cmake_parse_arguments(PARSE_ARGV 1 ARG "USES_BINARY" "" "SOURCES;LIBS")
    list(TRANSFORM ARG_SOURCES PREPEND tests/${module}/)
    add_executable(test_${module} ${ARG_SOURCES})
    target_compile_options(test_${module} PRIVATE ${TERRACUT_WARNINGS})
    target_include_directories(test_${module} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(test_${module} PRIVATE terracut_test_main doctest::doctest ${ARG_LIBS})
    target_compile_definitions(test_${module} PRIVATE
      TERRACUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      TERRACUT_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
      TERRACUT_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/tests/reference"
      TERRACUT_BINARY="$<TARGET_FILE:terracut>")
    if(ARG_USES_BINARY)
      add_dependencies(test_${module} terracut)
    endif()
    # Exit code 77: a test that cannot run here (the local Slurm) reports itself skipped.
    doctest_discover_tests(test_${module} WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
      PROPERTIES SKIP_RETURN_CODE 77)
  endfunction()

  terracut_test(app USES_BINARY
    SOURCES test_compare_cli.cpp test_fee_cli.cpp test_fuzz_regressions.cpp test_hard_cases.cpp
            test_hostile.cpp test_output_dir.cpp test_run_command.cpp
    LIBS terracut_sim terracut_render nlohmann_json::nlohmann_json)
  target_sources(test_app PRIVATE src/app/output_dir.cpp)

  terracut_test(batch USES_BINARY
    SOURCES test_batch_cli.cpp test_plan.cpp test_study.cpp
    LIBS terracut_batch terracut_sim nlohmann_json::nlohmann_json)

  terracut_test(core
    SOURCES test_exp_no_errno.cpp test_lanes.cpp test_types.cpp
    LIBS terracut_core)
  # The shared test main's guard (docs/testing.md, "How CTest runs the test cases"): a
  # test-case filter that lets no test case through fails, with its message, instead of
  # passing with no assertion (a name CTest cut at a ';' did).
  add_test(NAME doctest_filter_matching_nothing_fails
    COMMAND sh -c "out=$(\"$0\" --test-case='no test case has this name' 2>&1); st=$?; echo \"$out\"; test $st -eq 1 && echo \"$out\" | grep -q 'no test case matches the filter'" $<TARGET_FILE:test_core>)

  terracut_test(cutting USES_BINARY
    SOURCES test_cutting_model.cpp test_fee.cpp test_fee_properties.cpp
            test_slicing.cpp test_slope_estimation.cpp test_slope_window.cpp test_wedge_physics.cpp
    LIBS terracut_cutting nlohmann_json::nlohmann_json)
  terracut_test(experiments USES_BINARY
    SOURCES test_experiments.cpp
    LIBS terracut_core nlohmann_json::nlohmann_json PkgConfig::STB)
  terracut_test(levelset
    SOURCES test_carve.cpp test_mesh_sdf.cpp test_sparse_grid.cpp test_terrain.cpp
            test_mesh_validity.cpp test_tool_shape.cpp test_volume.cpp test_volume_tracker.cpp
    LIBS terracut_levelset PkgConfig::STB)
  terracut_test(mesh
    SOURCES test_chunked_mesher.cpp test_marching_cubes.cpp
    LIBS terracut_mesh)
  terracut_test(particles
    SOURCES test_collision_mesh.cpp test_merge.cpp test_particle_system.cpp test_spawn.cpp test_surcharge.cpp
    LIBS terracut_particles)
  terracut_test(render USES_BINARY
    SOURCES test_compare.cpp test_image.cpp test_renderer.cpp
    LIBS terracut_render nlohmann_json::nlohmann_json)
  terracut_test(scene USES_BINARY
    SOURCES test_json_text_check.cpp test_layering.cpp test_motion.cpp test_scene.cpp test_scene_docs.cpp test_schema_rows.cpp
    LIBS terracut_scene)
  terracut_test(sim USES_BINARY
    SOURCES test_dynamic_tool.cpp test_surcharge_fee.cpp test_terrain_cut.cpp
            test_volume_budget.cpp test_step_log.cpp test_timing.cpp test_particle_density.cpp test_threads.cpp test_mesh_tool_width.cpp
            test_step_velocity.cpp test_symmetry.cpp
    LIBS terracut_sim)

  # tools/phase_instructions.sh (docs/performance.md "Instruction counts per phase") still
  # parses callgrind's profile: five steps of flat_cut give a line with every phase, none
  # negative. Skipped (77) where valgrind is not installed.
  add_test(NAME phase_instructions_five_steps
    COMMAND ${PROJECT_SOURCE_DIR}/tools/phase_instructions.sh -b $<TARGET_FILE:terracut> -d 0.05 flat_cut)
  set_tests_properties(phase_instructions_five_steps PROPERTIES SKIP_RETURN_CODE 77
    PASS_REGULAR_EXPRESSION "flat_cut: 5 steps, M instructions per step: carve [0-9]+[.][0-9]+ overlap [0-9]+[.][0-9]+ slope [0-9]+[.][0-9]+ fee [0-9]+[.][0-9]+ paper scope [0-9]+[.][0-9]+")

  # tools/cpu_speed.sh prints each CPU's time and the slowest/fastest ratio, and refuses a round
  # count that is not a positive integer (exit 2).
  add_test(NAME cpu_speed_prints_its_ratio COMMAND ${PROJECT_SOURCE_DIR}/tools/cpu_speed.sh 1)
  set_tests_properties(cpu_speed_prints_its_ratio PROPERTIES
    PASS_REGULAR_EXPRESSION "cpu [0-9]+: [0-9]+[.][0-9]+ s [(]median [0-9]+[.][0-9]+[)].*slowest/fastest [0-9]+[.][0-9][0-9]")
  add_test(NAME cpu_speed_refuses_zero_rounds
    COMMAND sh -c "\"$0\" 0; echo exit=$?" ${PROJECT_SOURCE_DIR}/tools/cpu_speed.sh)
  set_tests_properties(cpu_speed_refuses_zero_rounds PROPERTIES PASS_REGULAR_EXPRESSION "usage: .*exit=2")

  # The side-by-side tools of docs/performance.md ("Measuring on a virtual machine"), on
  # scenes cut to a few steps: tools/same_forces.py finds the same binary the same in its ten
  # configurations, and a binary computing with lighter soil different (exit 1);
  # tools/ab_rounds.py prints its table. Left out without python3 (./test.sh installs it).
  find_program(TERRACUT_PYTHON3 python3)
  if(TERRACUT_PYTHON3)
    add_test(NAME same_forces_same_binary
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/same_forces.py $<TARGET_FILE:terracut>
              $<TARGET_FILE:terracut> --set duration=0.1 --out ${PROJECT_BINARY_DIR}/same_forces_same)
    set_tests_properties(same_forces_same_binary PROPERTIES
      PASS_REGULAR_EXPRESSION "same       bulldozer_dome_slices_no_particles"
      FAIL_REGULAR_EXPRESSION "DIFFERENT|failed")
    add_test(NAME same_forces_finds_a_change
      COMMAND sh -c "\"$0\" \"$1\" \"$2\" \"$3\" --set duration=0.1 --out \"$4\"; echo exit=$?"
              ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/same_forces.py $<TARGET_FILE:terracut>
              ${PROJECT_SOURCE_DIR}/tests/data/terracut_lighter_soil.sh ${PROJECT_BINARY_DIR}/same_forces_change)
    set_tests_properties(same_forces_finds_a_change PROPERTIES
      ENVIRONMENT "TERRACUT_WRAPPED=$<TARGET_FILE:terracut>"
      PASS_REGULAR_EXPRESSION "DIFFERENT  flat_cut_threads1 [(]first at step 1[)].*exit=1")
    add_test(NAME ab_rounds_prints_its_table
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/ab_rounds.py $<TARGET_FILE:terracut>
              $<TARGET_FILE:terracut> --rounds 2 --scene ${PROJECT_SOURCE_DIR}/tests/data/scenes/flat_cut.json
              --set duration=0.05 --out ${PROJECT_BINARY_DIR}/ab_rounds)
    set_tests_properties(ab_rounds_prints_its_table PROPERTIES
      PASS_REGULAR_EXPRESSION "[|] paper scope [|] [0-9.]+ [(][0-9.]+-[0-9.]+[)] [|] [0-9.]+ [(][0-9.]+-[0-9.]+[)] [|] [0-9.]+ [(][0-9.]+-[0-9.]+[)] [|]")
    # tools/phase_profile.py on ten steps of known times (tests/data/timings_ten_steps.json:
    # carve 0.1 ms throughout, slope 0.05 ms but 0.2 ms in steps 4-7): the medians, the count
    # of steps under the other phase's median, and the steps that set the median; a pair that
    # misses; a file that is not a timings.json is refused with exit 2. (No ";" in the
    # expressions: CMake would split them into a list, of which any one passes.)
    add_test(NAME phase_profile_ten_steps
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/phase_profile.py
              ${PROJECT_SOURCE_DIR}/tests/data/timings_ten_steps.json --segments 5 --around 1)
    set_tests_properties(phase_profile_ten_steps PROPERTIES PASS_REGULAR_EXPRESSION
      "slope: median 50[.]0. per segment 50 50 200 200 50\nslope <= median carve [(]100[.]0[)]: 6 of 10 steps. 6 make median[(]slope[)] <= median[(]carve[)] [(]met[)]\nsteps that set the median of slope [(]ranks 3-6, 50[.]0-200[.]0[)]: 3-4, 8-9")
    add_test(NAME phase_profile_a_miss
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/phase_profile.py
              ${PROJECT_SOURCE_DIR}/tests/data/timings_ten_steps.json --pair carve/slope)
    set_tests_properties(phase_profile_a_miss PROPERTIES PASS_REGULAR_EXPRESSION
      "carve <= median slope [(]50[.]0[)]: 0 of 10 steps. 6 make median[(]carve[)] <= median[(]slope[)] [(]missed. 6 more steps under it would meet it[)]")
    # tools/timing_summary.py (./run.sh's closing table) on a hand-written summary.json
    # (tests/data/summary_runs/a: carve 0.1, slope 0.15 ms) and a run without one; exit 2
    # without runs to read.
    add_test(NAME timing_summary_reads_a_run
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/timing_summary.py
              ${PROJECT_SOURCE_DIR}/tests/data/summary_runs a b)
    set_tests_properties(timing_summary_reads_a_run PROPERTIES PASS_REGULAR_EXPRESSION
      "[|] a [|] 10 [|] 2 [|] [*][*]0[.]300[*][*] [|] 0[.]100 [|] 0[.]020 [|] 0[.]150 [|] 0[.]030 [|] 1[.]50 [|] 1[.]0e-15 [|]\n[|] b [|] no summary[.]json [(]FileNotFoundError[)]")
    add_test(NAME timing_summary_refuses_no_runs
      COMMAND sh -c "\"$0\" \"$1\" \"$2\"; echo exit=$?" ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/timing_summary.py
              ${PROJECT_SOURCE_DIR}/tests/data/summary_runs/missing)
    set_tests_properties(timing_summary_refuses_no_runs PROPERTIES PASS_REGULAR_EXPRESSION "exit=2")
    add_test(NAME phase_profile_refuses_a_non_timings_file
      COMMAND sh -c "\"$0\" \"$1\" \"$2\"; echo exit=$?" ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/phase_profile.py
              ${PROJECT_SOURCE_DIR}/tests/data/scenes/flat_cut.json)
    set_tests_properties(phase_profile_refuses_a_non_timings_file PROPERTIES
      PASS_REGULAR_EXPRESSION "not a timings.json.*exit=2")
    # Independent checks (docs/testing.md): `terracut fee` against a trial-wedge minimum written
    # in Python from docs/model.md section 5 alone, on 120 random wedges; and 40 random variants
    # of the experiments and hard cases, each exiting 0 with finite logs, a kept volume budget
    # and its frames, or 2 with an error and no output (at least 10 of the 40 must run).
    add_test(NAME fee_against_an_independent_minimum
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/fee_reference.py --terracut $<TARGET_FILE:terracut>
              --cases 120 --seed 1)
    set_tests_properties(fee_against_an_independent_minimum PROPERTIES
      PASS_REGULAR_EXPRESSION "fee_reference: 120 cases, 0 failing")
    add_test(NAME random_scene_variants_hold
      COMMAND ${TERRACUT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/random_scenes.py --terracut $<TARGET_FILE:terracut>
              --runs 40 --seed 1 --out ${PROJECT_BINARY_DIR}/random_scenes)
    set_tests_properties(random_scene_variants_hold PROPERTIES
      PASS_REGULAR_EXPRESSION "random_scenes: 40 runs, [1-9][0-9]+ ran, [0-9]+ refused with exit 2, 0 failing")
  else()
    message(STATUS "python3 not found: the tests of tools/same_forces.py, tools/ab_rounds.py, tools/phase_profile.py, tools/fee_reference.py and tools/random_scenes.py are left out")
  endif()
  # tools/plot_study.py with nothing to put on log axes (only the reference ran, every error 0,
  # a convergence axis at round-off) still writes its figures. With /usr/bin/python3, as
  # `terracut study` runs it; skipped (77) where matplotlib is not installed (./run.sh and
  # ./test.sh install it).
  if(EXISTS /usr/bin/python3)
    add_test(NAME plot_study_without_positive_errors
      COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/data/plot_study_no_errors.py
              ${PROJECT_SOURCE_DIR}/tools/plot_study.py ${PROJECT_BINARY_DIR}/plot_study_no_errors)
    set_tests_properties(plot_study_without_positive_errors PROPERTIES SKIP_RETURN_CODE 77)
  endif()

  # The install works: install into the build tree and render one frame with the installed
  # command, from outside the source and build trees' shader directories.
  add_test(NAME install_renders_a_frame
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DPREFIX=${PROJECT_BINARY_DIR}/install_test
      -DSCENE=${PROJECT_SOURCE_DIR}/tests/data/scenes/flat_cut.json
      -P ${PROJECT_SOURCE_DIR}/tests/install_test.cmake)
endif()
