cmake_minimum_required(VERSION 3.25)
project(segcat VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SEGCAT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SEGCAT_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(SEGCAT_BUILD_BENCH "Build the benchmarks" ON)
option(SEGCAT_BUILD_APPS "Build the segcat command line and its end-to-end tests" ON)
option(SEGCAT_WITH_PCL "PCD input and the PCL benchmark peer" ON)
option(SEGCAT_WITH_OPENNI2 "Live OpenNI2 cameras" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
# Link only the shared libraries a binary uses: PCL's pkg-config pulls in ~200 (VTK, Qt, ...) that
# cost ~0.4 s of dynamic linking at every start of segcat and of every test.
add_link_options(-Wl,--as-needed)
# Rebuilds of unchanged files (other worktrees, sanitizer build) come from the cache when it exists.
find_program(SEGCAT_CCACHE ccache)
if(SEGCAT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SEGCAT_CCACHE})
endif()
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
find_package(PkgConfig REQUIRED)
if(SEGCAT_WITH_PCL)
  # PCL through pkg-config (target PkgConfig::PCL): Debian's PCLConfig.cmake pulls in VTK, whose
  # exported VTK::mpi target is broken (MPI::MPI_C missing), and we need no VTK.
  pkg_check_modules(PCL REQUIRED IMPORTED_TARGET pcl_common pcl_io pcl_segmentation pcl_features)
endif()
if(SEGCAT_WITH_OPENNI2)
  pkg_check_modules(OPENNI2 IMPORTED_TARGET libopenni2)
  if(NOT OPENNI2_FOUND)
    message(STATUS "OpenNI2 not found: live cameras disabled")
    set(SEGCAT_WITH_OPENNI2 OFF)
  endif()
endif()

# segcat_module(NAME DEPS...) builds src/NAME/*.cpp into the static library segcat_NAME.
# Lower modules never link (or include) higher ones.
function(segcat_module name)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(NOT sources)  # a module whose sources have not landed yet: headers only
    add_library(segcat_${name} INTERFACE)
    target_include_directories(segcat_${name} INTERFACE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(segcat_${name} INTERFACE ${ARGN})
    return()
  endif()
  add_library(segcat_${name} STATIC ${sources})
  target_include_directories(segcat_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include
                                            PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(segcat_${name} PUBLIC ${ARGN})
endfunction()

add_subdirectory(src)
if(SEGCAT_BUILD_APPS)
  add_subdirectory(apps/segcat)
endif()
if(SEGCAT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEGCAT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
