# drummix: YADE plugins (libdrummix.so) and their C++ unit tests.
#
#   cmake -S . -B build -DYADE_SOURCE_DIR=... -DYADE_BUILD_DIR=... -DYADE_PREFIX=...
#   cmake --build build && cmake --install build    # scripts/setup.sh does all of this
#
# The plugin is compiled with exactly the definitions, include directories and flags YADE
# was built with, read from YADE's build tree (never retyped). Without YADE_BUILD_DIR only
# the header-only kernels and their tests are built.
cmake_minimum_required(VERSION 3.16)
project(drummix LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(YADE_SOURCE_DIR "" CACHE PATH "YADE source tree")
set(YADE_BUILD_DIR "" CACHE PATH "Configured YADE build tree (its CMakeFiles/pkg_common.dir/flags.make is read)")
set(YADE_PREFIX "" CACHE PATH "YADE install prefix (holds bin/yade)")
set(DRUMMIX_OVERLAY "${CMAKE_BINARY_DIR}/yade-overlay" CACHE PATH
    "YADE prefix overlay: YADE's install tree as symlinks plus our plugin; bin/yade runs it")

set(DRUMMIX_AVX2 AUTO CACHE STRING
    "Compile the plugin for AVX2 with floating-point contraction off (results bit-identical to the generic build): AUTO (when this compiler and this machine have it), ON, OFF")
set_property(CACHE DRUMMIX_AVX2 PROPERTY STRINGS AUTO ON OFF)
string(TOUPPER "${DRUMMIX_AVX2}" _avx2)
if(NOT _avx2 MATCHES "^(AUTO|ON|OFF)$")
  message(FATAL_ERROR "DRUMMIX_AVX2=${DRUMMIX_AVX2} (allowed: AUTO, ON, OFF)")
endif()
if(_avx2 STREQUAL "AUTO")
  # The plugin is built where it runs (scripts/setup.sh): ask this machine's CPU.
  set(_probe "${CMAKE_BINARY_DIR}/avx2_probe.cpp")
  file(WRITE "${_probe}" "int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"avx2\") ? 0 : 1; }\n")
  try_run(_avx2_run _avx2_compiles "${CMAKE_BINARY_DIR}/avx2_probe" "${_probe}" COMPILE_DEFINITIONS -mavx2)
  if(_avx2_compiles AND _avx2_run EQUAL 0)
    set(_avx2 ON)
  else()
    set(_avx2 OFF)
  endif()
endif()
set(DRUMMIX_AVX2_ENABLED ${_avx2} CACHE INTERNAL "DRUMMIX_AVX2 as resolved")
message(STATUS "drummix plugin for AVX2: ${_avx2} (DRUMMIX_AVX2=${DRUMMIX_AVX2})")

find_package(Eigen3 REQUIRED NO_MODULE)

# --- kernels (header-only) and their tests --------------------------------------------
add_library(drummix_kernels INTERFACE)
target_include_directories(drummix_kernels INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/yade_plugins)

enable_testing()
find_package(GTest REQUIRED)
add_executable(kernel_tests tests/cpp/test_kernels.cpp tests/cpp/test_arena.cpp tests/cpp/test_collider_kernels.cpp tests/cpp/test_facet_plane.cpp)
target_link_libraries(kernel_tests PRIVATE drummix_kernels Eigen3::Eigen GTest::gtest GTest::gtest_main)
target_compile_options(kernel_tests PRIVATE -Wall -Wextra -Wpedantic -Werror)
include(GoogleTest)
gtest_discover_tests(kernel_tests)

# --- benchmarks that need no YADE (not tests: run by hand, see their headers) ---------
find_package(OpenMP REQUIRED)
add_executable(bench_coherence bench/coherence.cpp)
target_link_libraries(bench_coherence PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(bench_coherence PRIVATE -O2 -Wall -Wextra -Wpedantic -Werror)

# --- the YADE plugin ------------------------------------------------------------------
if(YADE_BUILD_DIR)
  set(_flags_file "${YADE_BUILD_DIR}/CMakeFiles/pkg_common.dir/flags.make")
  if(NOT EXISTS "${_flags_file}")
    message(FATAL_ERROR "YADE_BUILD_DIR=${YADE_BUILD_DIR}: no ${_flags_file}; is it a configured YADE build tree?")
  endif()
  foreach(_key CXX_DEFINES CXX_INCLUDES CXX_FLAGS)
    file(STRINGS "${_flags_file}" _line REGEX "^${_key} = ")
    string(REGEX REPLACE "^${_key} = " "" _line "${_line}")
    separate_arguments(_args UNIX_COMMAND "${_line}")
    set(YADE_${_key} ${_args})
  endforeach()
  # Include directories (-I dir, -isystem dir) as a list of paths. YADE's headers are not ours
  # to keep warning-free, so they are included as system headers.
  set(YADE_INCLUDE_DIRS "")
  set(_next_is_dir OFF)
  foreach(_arg ${YADE_CXX_INCLUDES})
    if(_next_is_dir)
      list(APPEND YADE_INCLUDE_DIRS "${_arg}")
      set(_next_is_dir OFF)
    elseif(_arg STREQUAL "-isystem" OR _arg STREQUAL "-I")
      set(_next_is_dir ON)
    elseif(_arg MATCHES "^-I(.+)")
      list(APPEND YADE_INCLUDE_DIRS "${CMAKE_MATCH_1}")
    endif()
  endforeach()
  # -save-temps only lowers compiler memory and litters the build dir; -fPIC comes from CMake.
  list(REMOVE_ITEM YADE_CXX_DEFINES "-save-temps")
  list(FILTER YADE_CXX_DEFINES EXCLUDE REGEX "_EXPORTS$")  # pkg_common's own export macro
  list(REMOVE_ITEM YADE_CXX_FLAGS "-save-temps")

  file(GLOB _yade_libdir LIST_DIRECTORIES true "${YADE_PREFIX}/lib*/*/yade" "${YADE_PREFIX}/lib*/yade")
  list(GET _yade_libdir 0 YADE_LIB_DIR)
  if(NOT EXISTS "${YADE_LIB_DIR}/py/yade/__init__.py")
    message(FATAL_ERROR "YADE_PREFIX=${YADE_PREFIX}: no installed YADE library directory (lib/*/yade/py/yade/__init__.py)")
  endif()
  foreach(_lib yade pkg_common pkg_dem)
    find_library(YADE_LIB_${_lib} NAMES ${_lib} PATHS "${YADE_LIB_DIR}" NO_DEFAULT_PATH REQUIRED)
  endforeach()

  add_library(drummix SHARED
    yade_plugins/physics/CohHertzMindlin.cpp
    yade_plugins/physics/FacetPatches.cpp
    yade_plugins/drum/DrumRotationEngine.cpp
    yade_plugins/fastpath/VerletInteractionLoop.cpp
    yade_plugins/fastpath/LeanNewtonIntegrator.cpp
    yade_plugins/fastpath/StepWatch.cpp
    yade_plugins/fastpath/KnownEngines.cpp
    yade_plugins/fastpath/GridCollider.cpp)
  target_link_libraries(drummix PRIVATE drummix_kernels ${YADE_LIB_yade} ${YADE_LIB_pkg_common} ${YADE_LIB_pkg_dem})
  target_include_directories(drummix SYSTEM PRIVATE ${YADE_INCLUDE_DIRS})
  # -fno-math-errno: sqrt inlined without its errno branch, so repeated roots can be shared;
  # results are unchanged (IEEE sqrt either way).
  target_compile_options(drummix PRIVATE ${YADE_CXX_DEFINES} ${YADE_CXX_FLAGS} -Wextra -fno-math-errno)
  if(DRUMMIX_AVX2_ENABLED)
    # Three-operand VEX forms and some 2-4 wide arithmetic: -10 % instructions a drum step.
    # Contraction stays off (no FMA), so every result rounds as in YADE's own build.
    target_compile_options(drummix PRIVATE -mavx2 -ffp-contract=off)
  endif()
  set_target_properties(drummix PROPERTIES BUILD_RPATH "${YADE_LIB_DIR}" INSTALL_RPATH "${YADE_LIB_DIR}")
  target_link_options(drummix PRIVATE -fopenmp)

  # The overlay prefix: YADE_PREFIX mirrored as symlinks, our plugin where YADE's loader walks.
  string(REPLACE "${YADE_PREFIX}" "${DRUMMIX_OVERLAY}" _overlay_libdir "${YADE_LIB_DIR}")
  install(CODE "
    execute_process(COMMAND cp -rs --remove-destination \"${YADE_PREFIX}/.\" \"${DRUMMIX_OVERLAY}/\" RESULT_VARIABLE _rc)
    if(_rc)
      message(FATAL_ERROR \"cannot mirror ${YADE_PREFIX} into ${DRUMMIX_OVERLAY}\")
    endif()
    file(WRITE \"${CMAKE_BINARY_DIR}/yade.env\" \"DRUMMIX_OVERLAY=${DRUMMIX_OVERLAY}\\nYADE_REAL_PREFIX=${YADE_PREFIX}\\nYADE_SOURCE_DIR=${YADE_SOURCE_DIR}\\nYADE_BUILD_DIR=${YADE_BUILD_DIR}\\n\")
  ")
  install(TARGETS drummix LIBRARY DESTINATION "${_overlay_libdir}/plugins")
endif()
