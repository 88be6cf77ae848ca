cmake_minimum_required(VERSION 3.25)
# The one version of segcat: the installed package, segcat/version.hpp and `segcat --version`.
project(segcat VERSION 0.2.0 LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# C++20 for segcat's own sources; consumers get it through the targets' cxx_std_20 feature.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Build type, warnings, link flags and the compiler cache only when segcat is the project being
# built: a parent project that adds segcat with add_subdirectory keeps its own settings.
if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  add_compile_options(-Wall -Wextra -Wpedantic)
  # Link only the shared libraries a binary uses: PCL's pkg-config pulls in ~200 (VTK, Qt, ...) that
  # cost ~0.4 s of dynamic linking at every start of segcat and of every test.
  add_link_options(-Wl,--as-needed)
  # Rebuilds of unchanged files (other worktrees, sanitizer build) come from the cache when it exists.
  find_program(SEGCAT_CCACHE ccache)
  if(SEGCAT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${SEGCAT_CCACHE})
  endif()
endif()

option(SEGCAT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Tests, benchmarks and the command line default to on only in segcat's own tree.
option(SEGCAT_BUILD_TESTS "Build the unit and end-to-end tests" ${PROJECT_IS_TOP_LEVEL})
option(SEGCAT_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(SEGCAT_BUILD_APPS "Build the segcat command line and its end-to-end tests"
       ${PROJECT_IS_TOP_LEVEL})
option(SEGCAT_WITH_PCL "PCD input and the PCL benchmark peer" ON)
option(SEGCAT_WITH_OPENNI2 "Live OpenNI2 cameras" ON)
option(SEGCAT_WITH_ROSBAG "ROS 1 bag input (Debian's rosbag_storage; off when it is missing)" ON)
option(SEGCAT_INSTALL "Install the headers, libraries, CMake package and segcat.pc"
       ${PROJECT_IS_TOP_LEVEL})

# The Python bindings (python/, `import segcat`): on by default in segcat's own tree when Debian's
# pybind11 and numpy are there, for Debian's interpreter (a pyenv or venv python3 earlier on PATH
# lacks Debian's numpy). Off under the sanitizers: python3 itself is not built with them.
set(SEGCAT_PYTHON_DEFAULT OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT SEGCAT_SANITIZE)
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter for the bindings")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  find_package(pybind11 2.6 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE numpy_missing
                    OUTPUT_QUIET ERROR_QUIET)
    if(NOT numpy_missing)
      set(SEGCAT_PYTHON_DEFAULT ON)
    endif()
  endif()
  if(NOT SEGCAT_PYTHON_DEFAULT)
    message(STATUS "pybind11, numpy or ${Python3_EXECUTABLE} missing: Python bindings disabled")
  endif()
endif()
option(SEGCAT_BUILD_PYTHON "Build the Python module segcat (python/)" ${SEGCAT_PYTHON_DEFAULT})

if(SEGCAT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Eigen switches to its own aligned allocator under ASan; PCL (built without it) frees and
  # allocates Eigen-aligned vectors with malloc, so both sides must agree: glibc's and ASan's malloc
  # are 16-byte aligned on x86-64, as Eigen needs.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(PkgConfig REQUIRED)
# The frame PNGs' encoder (src/io/png_writer.cpp; docs/architecture.md "PNG settings").
pkg_check_modules(SEGCAT_DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
if(SEGCAT_WITH_PCL)
  # PCL through pkg-config (target PkgConfig::SEGCAT_PCL): Debian's PCLConfig.cmake pulls in VTK,
  # whose exported VTK::mpi target is broken (MPI::MPI_C missing), and we need no VTK. The SEGCAT_
  # prefix keeps the names apart from a parent project's; segcatConfig.cmake makes the same targets.
  # The libraries link PCL's io only; the segmentation peer's libraries (segmentation, features
  # and what they pull in) are linked by the loadable module segcat_pcl_peer alone (src/pcl_peer).
  set(SEGCAT_PCL_MODULES pcl_common pcl_io)
  pkg_check_modules(SEGCAT_PCL REQUIRED IMPORTED_TARGET ${SEGCAT_PCL_MODULES})
  pkg_check_modules(SEGCAT_PCL_PEER REQUIRED IMPORTED_TARGET pcl_common pcl_segmentation
                    pcl_features)
endif()
if(SEGCAT_WITH_OPENNI2)
  pkg_check_modules(SEGCAT_OPENNI2 IMPORTED_TARGET libopenni2)
  if(NOT SEGCAT_OPENNI2_FOUND)
    message(STATUS "OpenNI2 not found: live cameras disabled")
    set(SEGCAT_WITH_OPENNI2 OFF)
  endif()
endif()
if(SEGCAT_WITH_ROSBAG)
  include(cmake/segcat_rosbag.cmake)
  if(NOT SEGCAT_ROSBAG_FOUND)
    message(STATUS "rosbag_storage or the ROS message headers not found: ROS bag input disabled")
    set(SEGCAT_WITH_ROSBAG OFF)
  endif()
endif()

# segcat_module(NAME DEPS...) builds src/NAME/*.cpp into the static library segcat_NAME, exported
# and aliased as segcat::NAME. Lower modules never link (or include) higher ones.
function(segcat_module name)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(NOT sources)  # a module whose sources have not landed yet: headers only
    add_library(segcat_${name} INTERFACE)
    set(scope INTERFACE)
  else()
    add_library(segcat_${name} STATIC ${sources})
    set(scope PUBLIC)
    target_include_directories(segcat_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  endif()
  if(SEGCAT_BUILD_PYTHON AND sources)
    # The Python module is a shared object, so the static libraries it links must be
    # position-independent; without semantic interposition the code stays as the PIE code of the
    # executables (same inlining).
    set_target_properties(segcat_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_compile_options(segcat_${name} PRIVATE -fno-semantic-interposition)
  endif()
  add_library(segcat::${name} ALIAS segcat_${name})
  target_include_directories(
    segcat_${name} ${scope} $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(segcat_${name} ${scope} cxx_std_20)
  target_link_libraries(segcat_${name} ${scope} ${ARGN})
  set_target_properties(segcat_${name} PROPERTIES EXPORT_NAME ${name})
  set_property(GLOBAL APPEND PROPERTY SEGCAT_MODULES segcat_${name})
endfunction()

# segcat/version.hpp, generated from the project() version.
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in
               ${PROJECT_BINARY_DIR}/include/segcat/version.hpp @ONLY)

add_subdirectory(src)
# segcat::segcat: every module (the target is segcat_all here, as `segcat` is the command line).
get_property(SEGCAT_MODULES GLOBAL PROPERTY SEGCAT_MODULES)
add_library(segcat_all INTERFACE)
target_link_libraries(segcat_all INTERFACE ${SEGCAT_MODULES})
set_target_properties(segcat_all PROPERTIES EXPORT_NAME segcat)
add_library(segcat::segcat ALIAS segcat_all)
if(SEGCAT_BUILD_APPS)
  add_subdirectory(apps/segcat)
endif()
if(SEGCAT_INSTALL)
  include(cmake/install.cmake)
endif()
if(SEGCAT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEGCAT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SEGCAT_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
    find_package(pybind11 2.6 CONFIG REQUIRED)
  endif()
  add_subdirectory(python)
endif()
