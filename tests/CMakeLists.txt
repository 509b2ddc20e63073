# SPDX-License-Identifier: MIT
# Each tests/test_*.c is one executable and one CTest test, run from the repo root.
file(GLOB DCTCAL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${DCTCAL_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dctcal_lib)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE _POSIX_C_SOURCE=200809L
                             DCTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             DCTCAL_BINARY="$<TARGET_FILE:dctcal>")
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT 1200)
endforeach()
