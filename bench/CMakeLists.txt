find_package(benchmark REQUIRED)
# One Google Benchmark program per bench/bench_*.cpp.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE segcat_eval opencv_imgcodecs benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE SEGCAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
# The soak run (bench/soak.cpp): a plain program, run by scripts/soak.sh from `make bench`.
add_executable(soak soak.cpp)
target_link_libraries(soak PRIVATE segcat_eval opencv_imgcodecs)
set_target_properties(soak PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
