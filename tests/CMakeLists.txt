# SPDX-License-Identifier: MIT
# Each tests/test_*.c is one executable and one CTest test, run from the repo root.
file(GLOB DCTCAL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)

# The tests that drive the dctcal binary share one copy of their helpers (cli_run.h): run a
# command and capture its output and exit code, read a file, temporary folders.
add_library(dctcal_cli_run STATIC cli_run.c)
target_link_libraries(dctcal_cli_run PRIVATE dctcal_lib)
target_include_directories(dctcal_cli_run PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(dctcal_cli_run PRIVATE _POSIX_C_SOURCE=200809L DCTCAL_BINARY="$<TARGET_FILE:dctcal>")
set(DCTCAL_CLI_TESTS test_cli test_duplicate_shifts test_hostile_cli test_hostile_exit test_hostile_outputs
                     test_hostile_store test_hostile_labels test_version test_foreign_plant test_recalibrate
                     test_input_guards test_compare_report)

foreach(src ${DCTCAL_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dctcal_lib)
  if(name IN_LIST DCTCAL_CLI_TESTS)
    target_link_libraries(${name} PRIVATE dctcal_cli_run)
  endif()
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE _POSIX_C_SOURCE=200809L
                             DCTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             DCTCAL_BINARY="$<TARGET_FILE:dctcal>")
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT 1200)
endforeach()
target_compile_definitions(test_version PRIVATE DCTCAL_PROJECT_VERSION="${PROJECT_VERSION}")
target_link_libraries(test_tables PRIVATE PkgConfig::LIBXML2)
target_link_libraries(test_calibration_tables PRIVATE PkgConfig::LIBXML2 PkgConfig::JANSSON)
target_link_libraries(test_recalibrate PRIVATE PkgConfig::JANSSON)

# The installed tree: cmake --install into a temporary prefix, then a C program built against
# it through pkg-config and through find_package (tests/install/run.sh).
add_test(NAME test_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/run.sh ${PROJECT_BINARY_DIR}
                                   ${PROJECT_SOURCE_DIR} ${PROJECT_VERSION})
# A sanitized library needs the sanitizer runtime in every program linked against it.
set(DCTCAL_INSTALL_TEST_FLAGS "")
if(DCTCAL_SANITIZE)
  set(DCTCAL_INSTALL_TEST_FLAGS "-fsanitize=address,undefined")
endif()
set_tests_properties(test_install PROPERTIES TIMEOUT 300
                     ENVIRONMENT "CC=${CMAKE_C_COMPILER};DCTCAL_TEST_FLAGS=${DCTCAL_INSTALL_TEST_FLAGS}")

# The report test reads the HTML back with libxml2's HTML parser (Debian libxml2-dev).
pkg_check_modules(DCTCAL_TEST_LIBXML2 REQUIRED IMPORTED_TARGET libxml-2.0)
target_link_libraries(test_tables_report PRIVATE PkgConfig::DCTCAL_TEST_LIBXML2)

# The MPI batch: 2 ranks (--oversubscribe) against one process, and a killed job resumed
# (docs/mpi.md). Only when the executable is built with MPI; as root Open MPI needs the
# two variables below (../shared/deps.md), so the plain ctest command works everywhere.
if(DCTCAL_HAVE_MPI)
  add_executable(test_mpi_calibrate mpi/test_mpi_calibrate.c)
  target_link_libraries(test_mpi_calibrate PRIVATE dctcal_lib)
  target_include_directories(test_mpi_calibrate PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_mpi_calibrate PRIVATE _POSIX_C_SOURCE=200809L DCTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             DCTCAL_BINARY="$<TARGET_FILE:dctcal>" DCTCAL_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_mpi_calibrate dctcal)
  add_test(NAME test_mpi_calibrate COMMAND test_mpi_calibrate WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # LSAN_OPTIONS: Open MPI's own start-up and shutdown allocations are never freed, so under
  # DCTCAL_SANITIZE every rank's leak check failed; tests/mpi/lsan.supp suppresses leaks whose
  # stack passes through Open MPI's libraries only (why there, and why the slow unwinder).
  # Harmless without sanitizers; the caller's ASAN_OPTIONS still apply (not LSAN_OPTIONS).
  set(DCTCAL_MPI_LSAN "suppressions=${CMAKE_CURRENT_SOURCE_DIR}/mpi/lsan.supp:fast_unwind_on_malloc=0")
  set_tests_properties(test_mpi_calibrate PROPERTIES TIMEOUT 300
                       ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;LSAN_OPTIONS=${DCTCAL_MPI_LSAN}")
endif()
