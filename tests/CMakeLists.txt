find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module: tests/NAME/*.cpp -> test_NAME.
function(segcat_test name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${name} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cpp)
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  # The tests write and read images and videos with OpenCV directly, as a user would.
  target_link_libraries(test_${name} PRIVATE ${ARGN} opencv_imgcodecs opencv_videoio
                                             GTest::gtest_main GTest::gmock)
  target_compile_definitions(test_${name} PRIVATE SEGCAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(SEGCAT_BUILD_APPS)
    target_compile_definitions(test_${name} PRIVATE SEGCAT_BINARY="$<TARGET_FILE:segcat>")
    add_dependencies(test_${name} segcat)
  else()
    target_compile_definitions(test_${name} PRIVATE SEGCAT_BINARY="")
  endif()
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name})
endfunction()

segcat_test(core segcat_core)
segcat_test(io segcat_io)
segcat_test(segmentation segcat_segmentation segcat_synth)
segcat_test(features segcat_features segcat_synth)
segcat_test(tracking segcat_tracking segcat_synth)
segcat_test(objects segcat_objects segcat_synth)
segcat_test(synth segcat_synth)
segcat_test(pipeline segcat_pipeline segcat_synth)
segcat_test(eval segcat_eval)
if(SEGCAT_BUILD_APPS)  # end-to-end tests of the command line
  segcat_test(cli segcat_eval)
endif()
# The bag tests write bags with rosbag_storage (io/rosbag_writer.cpp, C++17 like the reader).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/io/rosbag_writer.cpp PROPERTIES
                            COMPILE_OPTIONS -std=c++17)
if(SEGCAT_WITH_ROSBAG)
  foreach(target IN ITEMS test_io test_cli)
    if(TARGET ${target})
      target_compile_definitions(${target} PRIVATE SEGCAT_WITH_ROSBAG=1)
      target_link_libraries(${target} PRIVATE segcat_deps::rosbag)
    endif()
  endforeach()
  if(TARGET test_cli)
    target_sources(test_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/io/rosbag_writer.cpp)
  endif()
endif()

# The installed package (cmake --install) used by a project outside the tree, through
# find_package(segcat) and pkg-config, on a real frame (tests/package/run_consumer.sh).
if(SEGCAT_INSTALL AND NOT SEGCAT_SANITIZE)  # the consumer is not built with the sanitizers
  add_test(NAME package.consumer
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.sh ${PROJECT_SOURCE_DIR}
                   ${PROJECT_BINARY_DIR})
  set_tests_properties(package.consumer PROPERTIES LABELS package SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
