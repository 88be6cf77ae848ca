# segcat_loadable_module(NAME USER MACRO LIBS...): src/NAME/NAME_module.cpp as the module
# libsegcat_NAME.so (BUILD/lib, hidden symbols, installed into LIBDIR/segcat by install.cmake),
# linking LIBS, which the static library USER opens with dlopen on first use
# (src/core/module.hpp) from MACRO_BUILD_PATH, else MACRO_INSTALL_PATH.
function(segcat_loadable_module name user macro)
  add_library(segcat_${name} MODULE ${PROJECT_SOURCE_DIR}/src/${name}/${name}_module.cpp)
  target_include_directories(segcat_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(segcat_${name} PRIVATE ${ARGN})
  target_compile_features(segcat_${name} PRIVATE cxx_std_20)
  set_target_properties(segcat_${name} PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  add_dependencies(${user} segcat_${name})
  target_compile_definitions(
    ${user}
    PRIVATE ${macro}_BUILD_PATH="$<TARGET_FILE:segcat_${name}>"
            ${macro}_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/segcat/$<TARGET_FILE_NAME:segcat_${name}>")
endfunction()

# Module order is the dependency order.
segcat_module(core opencv_core opencv_imgproc Eigen3::Eigen nlohmann_json::nlohmann_json
              ${CMAKE_DL_LIBS})
# OpenCV's codecs for the image formats other than PNG and JPEG, its video writer, its windows and
# the ximgproc peer: the ~300 libraries behind them are mapped only by the runs that use them.
segcat_loadable_module(opencv_extras segcat_core SEGCAT_OPENCV_EXTRAS opencv_imgcodecs
                       opencv_videoio opencv_highgui opencv_ximgproc)
# PNG and JPEG decoding (src/io/image_codec.cpp) and the frame PNGs' encoder.
segcat_module(io segcat_core PNG::PNG JPEG::JPEG PkgConfig::SEGCAT_DEFLATE)
get_target_property(io_type segcat_io TYPE)
if(SEGCAT_WITH_PCL AND io_type STREQUAL "STATIC_LIBRARY")
  # PCL's PCD reader runs in the PCL io module (src/pcl_io), loaded on first use: its VTK
  # dependencies are mapped only by the runs that read PCD files. The libraries use PCL's headers
  # (and pcl_common through them).
  segcat_loadable_module(pcl_io segcat_io SEGCAT_PCL_IO PkgConfig::SEGCAT_PCL)
  target_compile_definitions(segcat_io PRIVATE SEGCAT_WITH_PCL=1)
  target_link_libraries(segcat_io PRIVATE PkgConfig::SEGCAT_PCL)
endif()
if(SEGCAT_WITH_OPENNI2 AND io_type STREQUAL "STATIC_LIBRARY")
  target_compile_definitions(segcat_io PRIVATE SEGCAT_WITH_OPENNI2=1)
  target_link_libraries(segcat_io PRIVATE PkgConfig::SEGCAT_OPENNI2)
endif()
# rosbag_file.cpp is the only C++17 file: ROS 1's message headers do not compile as C++20.
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/io/rosbag_file.cpp PROPERTIES COMPILE_OPTIONS
                                                                                   -std=c++17)
if(SEGCAT_WITH_ROSBAG AND io_type STREQUAL "STATIC_LIBRARY")
  target_compile_definitions(segcat_io PRIVATE SEGCAT_WITH_ROSBAG=1)
  target_link_libraries(segcat_io PRIVATE segcat_deps::rosbag)
endif()
segcat_module(segmentation segcat_core)
# No errno from sqrt and no FP-trap semantics: lets the per-pixel kernels vectorise (same results).
target_compile_options(segcat_segmentation PRIVATE -fno-math-errno -fno-trapping-math)
segcat_module(features segcat_segmentation ZLIB::ZLIB)
segcat_module(tracking segcat_features)
# Camera odometry for the motion-compensated particles (Debian libopencv-contrib-dev).
get_target_property(tracking_type segcat_tracking TYPE)
if(tracking_type STREQUAL "STATIC_LIBRARY")
  target_link_libraries(segcat_tracking PRIVATE opencv_rgbd opencv_imgproc)
endif()
segcat_module(objects segcat_tracking)
segcat_module(synth segcat_io)
segcat_module(pipeline segcat_objects segcat_io segcat_synth)
segcat_module(eval segcat_pipeline segcat_synth)
# The segmentation peers and the labelled mOSD loader live in eval only (SPEC §8); the OpenCV
# peer runs in the OpenCV extras module.
get_target_property(eval_type segcat_eval TYPE)
if(eval_type STREQUAL "STATIC_LIBRARY")
  if(SEGCAT_WITH_PCL)
    target_compile_definitions(segcat_eval PRIVATE SEGCAT_WITH_PCL=1)
    target_link_libraries(segcat_eval PRIVATE PkgConfig::SEGCAT_PCL ${CMAKE_DL_LIBS})
    # The PCL peer is a module loaded on first use (src/pcl_peer/pcl_peer_abi.h): every other run
    # of segcat does not map PCL's segmentation and features libraries.
    segcat_loadable_module(pcl_peer segcat_eval SEGCAT_PCL_PEER PkgConfig::SEGCAT_PCL_PEER)
  endif()
endif()
