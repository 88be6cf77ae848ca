# The OpenCV extras module (src/opencv_extras): OpenCV's codecs for the image formats other than
# PNG and JPEG, its video writer, its windows and the ximgproc peer, loaded by core on first use
# (src/core/module.hpp) so that the other runs do not link the ~300 libraries behind them.
add_library(segcat_opencv_extras MODULE
            ${PROJECT_SOURCE_DIR}/src/opencv_extras/opencv_extras_module.cpp)
target_include_directories(segcat_opencv_extras PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(segcat_opencv_extras PRIVATE opencv_imgcodecs opencv_videoio opencv_highgui
                                                   opencv_ximgproc)
target_compile_features(segcat_opencv_extras PRIVATE cxx_std_20)
set_target_properties(segcat_opencv_extras PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

# Module order is the dependency order.
segcat_module(core opencv_core opencv_imgproc Eigen3::Eigen nlohmann_json::nlohmann_json
              ${CMAKE_DL_LIBS})
add_dependencies(segcat_core segcat_opencv_extras)
target_compile_definitions(
  segcat_core
  PRIVATE SEGCAT_OPENCV_EXTRAS_BUILD_PATH="$<TARGET_FILE:segcat_opencv_extras>"
          SEGCAT_OPENCV_EXTRAS_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/segcat/$<TARGET_FILE_NAME:segcat_opencv_extras>")
# PNG and JPEG decoding (src/io/image_codec.cpp) and the frame PNGs' encoder.
segcat_module(io segcat_core PNG::PNG JPEG::JPEG PkgConfig::SEGCAT_DEFLATE)
get_target_property(io_type segcat_io TYPE)
if(SEGCAT_WITH_PCL AND io_type STREQUAL "STATIC_LIBRARY")
  # PCL's PCD reader runs in the PCL io module (src/pcl_io), loaded on first use: its VTK
  # dependencies are mapped only by the runs that read PCD files. The libraries use PCL's headers
  # (and pcl_common through them).
  add_library(segcat_pcl_io MODULE ${PROJECT_SOURCE_DIR}/src/pcl_io/pcl_io_module.cpp)
  target_include_directories(segcat_pcl_io PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(segcat_pcl_io PRIVATE PkgConfig::SEGCAT_PCL)
  target_compile_features(segcat_pcl_io PRIVATE cxx_std_20)
  set_target_properties(segcat_pcl_io PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                 LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  add_dependencies(segcat_io segcat_pcl_io)
  target_compile_definitions(
    segcat_io
    PRIVATE SEGCAT_WITH_PCL=1 SEGCAT_PCL_IO_BUILD_PATH="$<TARGET_FILE:segcat_pcl_io>"
            SEGCAT_PCL_IO_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/segcat/$<TARGET_FILE_NAME:segcat_pcl_io>")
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
    add_library(segcat_pcl_peer MODULE ${PROJECT_SOURCE_DIR}/src/pcl_peer/pcl_peer_module.cpp)
    target_link_libraries(segcat_pcl_peer PRIVATE PkgConfig::SEGCAT_PCL_PEER)
    target_compile_features(segcat_pcl_peer PRIVATE cxx_std_20)
    set_target_properties(segcat_pcl_peer PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                     LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
    add_dependencies(segcat_eval segcat_pcl_peer)
    target_compile_definitions(
      segcat_eval
      PRIVATE SEGCAT_PCL_PEER_BUILD_PATH="$<TARGET_FILE:segcat_pcl_peer>"
              SEGCAT_PCL_PEER_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/segcat/$<TARGET_FILE_NAME:segcat_pcl_peer>")
  endif()
endif()
