# The libFuzzer targets (docs/reliability.md "Fuzzing"), a project of its own configured only by
# `make fuzz` (and CI's fuzz pass through it): clang, ASan + UBSan, and only the sources the
# parsers need.
cmake_minimum_required(VERSION 3.25)
project(segcat_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzzers need clang's libFuzzer: configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# -O1 with line tables: readable reports, fast enough to fuzz, short to build.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -gline-tables-only")
find_program(SEGCAT_CCACHE ccache)
if(SEGCAT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SEGCAT_CCACHE})
endif()

get_filename_component(SEGCAT_ROOT ${PROJECT_SOURCE_DIR}/.. ABSOLUTE)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SEGCAT_PCL REQUIRED IMPORTED_TARGET pcl_common pcl_io)
pkg_check_modules(SEGCAT_DEFLATE REQUIRED IMPORTED_TARGET libdeflate)

# A UBSan report must stop the run (libFuzzer then saves the input), not just print.
set(SEGCAT_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                           -fno-omit-frame-pointer)

# SEGCAT_FUZZ_PIPELINE=OFF (CI's fuzz pass, .ci/run) builds only the eight targets whose parsers
# need io, the template store and the SFV stream: a cold build of 40 % of the CPU time. The config
# and frames_jsonl targets need the pipeline modules (below) and are left to `make fuzz`.
option(SEGCAT_FUZZ_PIPELINE "also the config and frames_jsonl targets (compiles the pipeline)" ON)

# The parsers and what they call, instrumented for coverage. io/rosbag.cpp is built without
# SEGCAT_WITH_ROSBAG (as io/openni2.cpp without OpenNI2): the stub that io/source.cpp's openRosbag
# call needs; the bag itself is rosbag_storage's to parse.
set(parser_sources
    core/core.cpp core/module.cpp
    io/text.cpp io/poses.cpp io/intrinsics.cpp io/images.cpp io/image_codec.cpp io/pair_source.cpp
    io/tum.cpp io/seven_scenes.cpp io/pattern.cpp io/pcd.cpp
    io/source.cpp io/openni2.cpp io/rosbag.cpp
    features/sfv_stream.cpp
    objects/templates.cpp objects/template_store.cpp)
set(SEGCAT_FUZZERS pcd tum trajectory seven_scenes pattern intrinsics template_store sfv_stream)
if(SEGCAT_FUZZ_PIPELINE)
  # That is every module but eval: the config needs every stage's Params (their from_json lives
  # with the stage's code) and the motion estimator's check, and those files need the rest. Of
  # eval only the frames.jsonl reader.
  list(APPEND parser_sources
       io/video.cpp io/output.cpp io/png_writer.cpp
       segmentation/segmenter.cpp
       features/features.cpp
       tracking/tracker.cpp tracking/odometry.cpp
       objects/matcher.cpp objects/learner.cpp
       synth/scene.cpp synth/path.cpp synth/sequence.cpp synth/render.cpp synth/presets.cpp
       pipeline/config.cpp pipeline/learning.cpp pipeline/object_map.cpp pipeline/pipeline.cpp
       pipeline/detection_output.cpp
       eval/detected_frames.cpp)
  list(APPEND SEGCAT_FUZZERS config frames_jsonl)
endif()
list(TRANSFORM parser_sources PREPEND ${SEGCAT_ROOT}/src/)
add_library(segcat_fuzz_parsers STATIC ${parser_sources})
target_include_directories(segcat_fuzz_parsers PUBLIC ${SEGCAT_ROOT}/include ${SEGCAT_ROOT}/src)
# SEGCAT_FUZZ_PIPELINE: make_seeds writes the config seeds only with the pipeline (Config{} needs
# every stage's defaults). On the library, so that the precompiled headers stay reusable.
target_compile_definitions(segcat_fuzz_parsers PUBLIC SEGCAT_WITH_PCL=1 EIGEN_MALLOC_ALREADY_ALIGNED=1
                           SEGCAT_FUZZ_PIPELINE=$<BOOL:${SEGCAT_FUZZ_PIPELINE}>)
# Everything is compiled with coverage for libFuzzer (fuzzer-no-link); only the fuzzers link its
# main. The same flags everywhere let the fuzzers reuse the library's precompiled headers: the
# headers (Eigen, OpenCV, nlohmann-json, <regex>) are most of the build time, which CI pays cold.
# clang's -Wbitwise-conditional-parentheses flags the segmenter's branch-free masks, which g++
# (the project's compiler, warnings clean) accepts; the fuzz build is not where they are judged.
target_compile_options(segcat_fuzz_parsers PUBLIC ${SEGCAT_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link
                       -Wno-bitwise-conditional-parentheses)
target_link_libraries(segcat_fuzz_parsers PUBLIC opencv_core opencv_imgproc opencv_imgcodecs
                      opencv_videoio opencv_rgbd Eigen3::Eigen nlohmann_json::nlohmann_json
                      ZLIB::ZLIB PNG::PNG JPEG::JPEG Threads::Threads ${CMAKE_DL_LIBS}
                      PkgConfig::SEGCAT_PCL PkgConfig::SEGCAT_DEFLATE)
# The image formats segcat leaves to OpenCV (TIFF, PNM, ...) decode through the OpenCV extras
# module, built here with the same sanitizers (src/core/module.hpp).
add_library(segcat_opencv_extras MODULE ${SEGCAT_ROOT}/src/opencv_extras/opencv_extras_module.cpp)
target_include_directories(segcat_opencv_extras PRIVATE ${SEGCAT_ROOT}/src)
target_compile_options(segcat_opencv_extras PRIVATE ${SEGCAT_FUZZ_SANITIZERS})
target_link_libraries(segcat_opencv_extras PRIVATE opencv_imgcodecs opencv_videoio opencv_highgui
                                                   opencv_ximgproc)
# PCL's PCD reader runs in the PCL io module (src/pcl_io), built here the same way.
add_library(segcat_pcl_io MODULE ${SEGCAT_ROOT}/src/pcl_io/pcl_io_module.cpp)
target_include_directories(segcat_pcl_io PRIVATE ${SEGCAT_ROOT}/src)
target_compile_options(segcat_pcl_io PRIVATE ${SEGCAT_FUZZ_SANITIZERS})
target_compile_definitions(segcat_pcl_io PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
target_link_libraries(segcat_pcl_io PRIVATE PkgConfig::SEGCAT_PCL)
add_dependencies(segcat_fuzz_parsers segcat_opencv_extras segcat_pcl_io)
# Their paths only in the loaders' files, which therefore skip the precompiled headers (they need
# the same macros everywhere).
set_source_files_properties(
  ${SEGCAT_ROOT}/src/core/module.cpp
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON
             COMPILE_DEFINITIONS "SEGCAT_OPENCV_EXTRAS_BUILD_PATH=\"$<TARGET_FILE:segcat_opencv_extras>\";SEGCAT_OPENCV_EXTRAS_INSTALL_PATH=\"\"")
set_source_files_properties(
  ${SEGCAT_ROOT}/src/io/pcd.cpp
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON
             COMPILE_DEFINITIONS "SEGCAT_PCL_IO_BUILD_PATH=\"$<TARGET_FILE:segcat_pcl_io>\";SEGCAT_PCL_IO_INSTALL_PATH=\"\"")
target_precompile_headers(segcat_fuzz_parsers PRIVATE <Eigen/Geometry> <opencv2/core.hpp>
                          <nlohmann/json.hpp> <filesystem> <map> <regex> <string> <vector>)

foreach(name IN LISTS SEGCAT_FUZZERS)
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${SEGCAT_FUZZ_SANITIZERS})
  target_link_libraries(fuzz_${name} PRIVATE segcat_fuzz_parsers)
  target_precompile_headers(fuzz_${name} REUSE_FROM segcat_fuzz_parsers)
endforeach()

# The seed corpora's generator (fuzz/run.sh runs it); not a fuzzer.
add_executable(make_seeds make_seeds.cpp)
target_link_options(make_seeds PRIVATE ${SEGCAT_FUZZ_SANITIZERS})
target_link_libraries(make_seeds PRIVATE segcat_fuzz_parsers)
target_include_directories(make_seeds PRIVATE ${SEGCAT_ROOT}/tests)
target_precompile_headers(make_seeds REUSE_FROM segcat_fuzz_parsers)

