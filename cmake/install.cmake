# `cmake --install BUILD --prefix P`: the public headers (with the generated segcat/version.hpp),
# the static module libraries, the CMake package (segcatConfig.cmake, segcatConfigVersion.cmake,
# exported targets segcat::segcat and segcat::<module>), segcat.pc, and the command line.
set(SEGCAT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/segcat)

install(TARGETS ${SEGCAT_MODULES} segcat_all EXPORT segcatTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/segcat DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_BINARY_DIR}/include/segcat/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/segcat)
install(EXPORT segcatTargets NAMESPACE segcat:: DESTINATION ${SEGCAT_CMAKE_DIR}
        FILE segcatTargets.cmake)

# The config file finds what the exported targets name: OpenCV, Eigen, nlohmann_json, zlib,
# libdeflate and, as the libraries are static, the private ones too (OpenCV contrib modules, PCL,
# OpenNI2).
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/segcatConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/segcatConfig.cmake
                              INSTALL_DESTINATION ${SEGCAT_CMAKE_DIR})
# 0.x: a new minor version may change the API, so find_package(segcat 0.2) accepts 0.2.* only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/segcatConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/segcatConfig.cmake ${PROJECT_BINARY_DIR}/segcatConfigVersion.cmake
        DESTINATION ${SEGCAT_CMAKE_DIR})
if(SEGCAT_WITH_ROSBAG)
  install(FILES ${PROJECT_SOURCE_DIR}/cmake/segcat_rosbag.cmake DESTINATION ${SEGCAT_CMAKE_DIR})
endif()

# segcat.pc, relocatable: the prefix is found from the .pc file's own place (${pcfiledir}).
file(RELATIVE_PATH SEGCAT_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" SEGCAT_PC_TO_PREFIX "${SEGCAT_PC_TO_PREFIX}")
set(SEGCAT_PC_LIBS "")
list(REVERSE SEGCAT_MODULES)  # the highest module first, as static linking needs
foreach(module IN LISTS SEGCAT_MODULES)
  get_target_property(type ${module} TYPE)
  if(type STREQUAL "STATIC_LIBRARY")
    string(APPEND SEGCAT_PC_LIBS " -l${module}")
  endif()
endforeach()
list(REVERSE SEGCAT_MODULES)
set(SEGCAT_PC_REQUIRES "opencv4 eigen3 nlohmann_json zlib libpng libjpeg libdeflate")
if(SEGCAT_WITH_PCL)
  list(JOIN SEGCAT_PCL_MODULES " " pcl)
  string(APPEND SEGCAT_PC_REQUIRES " ${pcl}")
endif()
if(SEGCAT_WITH_OPENNI2)
  string(APPEND SEGCAT_PC_REQUIRES " libopenni2")
endif()
if(SEGCAT_WITH_ROSBAG)  # Debian's rosbag_storage.pc is unusable (it requires a missing pluginlib.pc)
  string(APPEND SEGCAT_PC_LIBS " -lrosbag_storage -lroscpp_serialization -lrostime -lcpp_common"
         " -lconsole_bridge")
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/segcat.pc.in ${PROJECT_BINARY_DIR}/segcat.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/segcat.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Loaded by segcat::detail::opencvExtras() from here once installed.
install(TARGETS segcat_opencv_extras LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/segcat)
if(TARGET segcat_pcl_io)  # loaded by segcat::detail::pclIo()
  install(TARGETS segcat_pcl_io LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/segcat)
endif()
if(TARGET segcat_pcl_peer)  # loaded by eval::PclOrganizedSegmenter from here once installed
  install(TARGETS segcat_pcl_peer LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/segcat)
endif()
if(SEGCAT_BUILD_APPS)
  install(TARGETS segcat RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
