# The Python package `segcat` in ${PROJECT_BINARY_DIR}/python/segcat: the pure-Python API
# (segcat/__init__.py) and the compiled core _segcat. `PYTHONPATH=build/python` imports it.
# NO_EXTRAS: no link-time optimisation (its serial link took longer than compiling the module, and
# the work is done in the libraries) and no strip step.
pybind11_add_module(_segcat MODULE NO_EXTRAS src/module.cpp src/pipeline.cpp)
target_link_libraries(_segcat PRIVATE segcat::segcat)
target_include_directories(_segcat PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set(SEGCAT_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/segcat)
set_target_properties(_segcat PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${SEGCAT_PYTHON_DIR})
# The static libraries are compiled as PIE (Debian's default), not PIC; exporting only the module's
# init function keeps every other symbol local, so the linker accepts their relocations and
# segcat's symbols cannot clash with another extension's.
target_link_options(_segcat PRIVATE
                    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/exports.map)
set_property(TARGET _segcat APPEND PROPERTY LINK_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/src/exports.map)

configure_file(segcat/__init__.py ${SEGCAT_PYTHON_DIR}/__init__.py COPYONLY)

if(SEGCAT_BUILD_TESTS)
  # `segcat segment` output the tests compare with (skipped without the command line).
  set(segcat_binary "")
  if(TARGET segcat)
    set(segcat_binary $<TARGET_FILE:segcat>)
  endif()
  # The pytest suite; data-dependent tests skip without ../shared/data (fail with
  # SEGCAT_REQUIRE_DATA=1, as the C++ tests).
  add_test(NAME python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(
    python.pytest
    PROPERTIES LABELS python TIMEOUT 600
               ENVIRONMENT
               "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;SEGCAT_SOURCE_DIR=${PROJECT_SOURCE_DIR};SEGCAT_BINARY=${segcat_binary}")
endif()
