# ROS 1 bag input: Debian's rosbag_storage and the ROS message runtime, as the imported target
# segcat_deps::rosbag (used by segcat's build and, installed beside it, by segcatConfig.cmake).
# Not through pkg-config or the catkin CMake files: Debian's rosbag_storage.pc requires a
# pluginlib.pc that no package ships, and rosbag/bag.h includes pluginlib, class_loader, rcpputils,
# rcutils and ament_index_cpp headers from their own folders. Sets SEGCAT_ROSBAG_FOUND.
set(SEGCAT_ROSBAG_FOUND FALSE)
if(TARGET segcat_deps::rosbag)
  set(SEGCAT_ROSBAG_FOUND TRUE)
  return()
endif()
set(_segcat_rosbag_vars)
foreach(header IN ITEMS rosbag/bag.h ros/serialization.h console_bridge/console.h)
  string(MAKE_C_IDENTIFIER "${header}" id)
  find_path(SEGCAT_ROSBAG_INC_${id} ${header})
  list(APPEND _segcat_rosbag_vars SEGCAT_ROSBAG_INC_${id})
endforeach()
# The headers that rosbag/bag.h includes from the ROS 2-style folders /usr/include/NAME/NAME/.
foreach(pair IN ITEMS pluginlib/class_loader.hpp class_loader/class_loader.hpp
                      rcpputils/shared_library.hpp rcutils/types.h
                      ament_index_cpp/get_package_prefix.hpp)
  string(REGEX MATCH "^[^/]+" folder "${pair}")
  string(MAKE_C_IDENTIFIER "${pair}" id)
  find_path(SEGCAT_ROSBAG_INC_${id} ${pair} PATH_SUFFIXES ${folder})
  list(APPEND _segcat_rosbag_vars SEGCAT_ROSBAG_INC_${id})
endforeach()
set(_segcat_rosbag_libs)
foreach(lib IN ITEMS rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
  find_library(SEGCAT_ROSBAG_LIB_${lib} ${lib})
  list(APPEND _segcat_rosbag_vars SEGCAT_ROSBAG_LIB_${lib})
  list(APPEND _segcat_rosbag_libs ${SEGCAT_ROSBAG_LIB_${lib}})
endforeach()
set(_segcat_rosbag_ok TRUE)
set(_segcat_rosbag_includes)
foreach(var IN LISTS _segcat_rosbag_vars)
  if(NOT ${var})
    set(_segcat_rosbag_ok FALSE)
  elseif(var MATCHES "^SEGCAT_ROSBAG_INC_")
    list(APPEND _segcat_rosbag_includes ${${var}})
  endif()
endforeach()
if(_segcat_rosbag_ok)
  list(REMOVE_DUPLICATES _segcat_rosbag_includes)
  add_library(segcat_deps::rosbag INTERFACE IMPORTED)
  set_target_properties(segcat_deps::rosbag PROPERTIES
                        INTERFACE_INCLUDE_DIRECTORIES "${_segcat_rosbag_includes}"
                        INTERFACE_LINK_LIBRARIES "${_segcat_rosbag_libs}")
  set(SEGCAT_ROSBAG_FOUND TRUE)
endif()
unset(_segcat_rosbag_vars)
unset(_segcat_rosbag_libs)
unset(_segcat_rosbag_includes)
unset(_segcat_rosbag_ok)
