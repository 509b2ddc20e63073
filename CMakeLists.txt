# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.20)
project(dctcal VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DCTCAL_WERROR "Treat warnings as errors (CI turns it on; a user build never fails on a warning)" OFF)
option(DCTCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DCTCAL_TESTS "Build the test suite" ON)
option(DCTCAL_MPI "Build dctcal calibrate with MPI (mpirun -np N, docs/mpi.md) when MPI is found" ON)

# Same floating-point results on every build: no fused multiply-add contraction.
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -ffp-contract=off)
if(DCTCAL_WERROR)
  add_compile_options(-Werror)
endif()
if(DCTCAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

find_package(SUNDIALS 6 CONFIG REQUIRED COMPONENTS cvodes arkode nvecserial sunlinsoldense sunmatrixdense)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CYAML REQUIRED IMPORTED_TARGET libcyaml)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson>=2.14)
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)
find_package(Threads REQUIRED)
# Optional: without MPI (or with -DDCTCAL_MPI=OFF) dctcal calibrate runs on threads only.
if(DCTCAL_MPI)
  find_package(MPI COMPONENTS C)
endif()
set(DCTCAL_HAVE_MPI ${MPI_C_FOUND})

# The library is every part folder under src/ (docs/architecture.md) except src/cli/, which is
# the executable. Private headers are included by their path under src/ ("model/model_impl.h").
file(GLOB_RECURSE DCTCAL_LIB_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.c)
list(FILTER DCTCAL_LIB_SOURCES EXCLUDE REGEX "^${PROJECT_SOURCE_DIR}/src/cli/")
# The MPI batch goes into the executable only: the library (and whatever links it) stays MPI-free.
list(FILTER DCTCAL_LIB_SOURCES EXCLUDE REGEX "/src/calibrate/batch_mpi\\.c$")
add_library(dctcal_lib STATIC ${DCTCAL_LIB_SOURCES})
set_target_properties(dctcal_lib PROPERTIES OUTPUT_NAME dctcal)
set_target_properties(dctcal_lib PROPERTIES EXPORT_NAME dctcal)
target_include_directories(dctcal_lib PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dctcal_lib PUBLIC SUNDIALS::cvodes SUNDIALS::arkode SUNDIALS::nvecserial
                      SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense PkgConfig::CYAML PkgConfig::YAML
                      PkgConfig::NLOPT PkgConfig::IPOPT PkgConfig::SQLITE PkgConfig::JANSSON PkgConfig::NETTLE
                      Threads::Threads m)
target_compile_definitions(dctcal_lib PRIVATE _POSIX_C_SOURCE=200809L)

# The source revision (dctcal --version, the calibration tables' provenance) is read at every
# build, not only at configure time; the header changes only when the revision does.
set(DCTCAL_REVISION_HEADER ${PROJECT_BINARY_DIR}/generated/dctcal_revision.h)
add_custom_target(dctcal_revision
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${DCTCAL_REVISION_HEADER}
                          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/revision.cmake
                  BYPRODUCTS ${DCTCAL_REVISION_HEADER} VERBATIM)

file(GLOB DCTCAL_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.c)
function(dctcal_cli_executable name)
  add_executable(${name} ${DCTCAL_CLI_SOURCES})
  add_dependencies(${name} dctcal_revision)
  target_link_libraries(${name} PRIVATE dctcal_lib)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_BINARY_DIR}/generated)
  target_compile_definitions(${name} PRIVATE _POSIX_C_SOURCE=200809L)
endfunction()
dctcal_cli_executable(dctcal)
if(DCTCAL_HAVE_MPI)
  # dctcal itself never links MPI: loading Open MPI's libraries made every plain run 7 %
  # slower (results/bench_simulate.md). Started by an MPI launcher, it runs dctcal-mpi, the
  # same program with the MPI batch, from its own folder (src/cli/main.c).
  dctcal_cli_executable(dctcal-mpi)
  target_sources(dctcal-mpi PRIVATE ${PROJECT_SOURCE_DIR}/src/calibrate/batch_mpi.c)
  target_link_libraries(dctcal-mpi PRIVATE MPI::MPI_C)
  target_compile_definitions(dctcal-mpi PRIVATE DCTCAL_HAVE_MPI=1)
  target_compile_definitions(dctcal PRIVATE DCTCAL_MPI_BUILD="dctcal-mpi")
  add_dependencies(dctcal dctcal-mpi)
  message(STATUS "dctcal: MPI found (${MPI_C_LIBRARIES}): mpirun -np N dctcal calibrate spreads the searches")
else()
  message(STATUS "dctcal: built without MPI: dctcal calibrate runs on threads")
endif()

include(cmake/install.cmake)

option(DCTCAL_BENCH "Build the benchmarks in bench/" ON)
if(DCTCAL_BENCH)
  foreach(b bench_simulate bench_fidelity bench_gradient)
    add_executable(${b} bench/${b}.c)
    target_link_libraries(${b} PRIVATE dctcal_lib)
    target_compile_definitions(${b} PRIVATE _POSIX_C_SOURCE=200809L)
  endforeach()
endif()

if(DCTCAL_TESTS)
  # The tests read the CDFX back with an XML parser of their own (the library writes it as text).
  pkg_check_modules(LIBXML2 REQUIRED IMPORTED_TARGET libxml-2.0)
  enable_testing()
  add_subdirectory(tests)
endif()
