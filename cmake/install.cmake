# SPDX-License-Identifier: MIT
# cmake --install build --prefix X: X/bin/dctcal (and X/bin/dctcal-mpi), X/include/dctcal/*.h, X/LIBDIR/libdctcal.a,
# X/LIBDIR/pkgconfig/dctcal.pc and X/LIBDIR/cmake/dctcal/ (find_package(dctcal): dctcal::dctcal).
# Both package files are relocatable: they locate the tree from their own folder.
include(CMakePackageConfigHelpers)

install(TARGETS dctcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET dctcal-mpi) # beside dctcal, which runs it when an MPI launcher starts it
  install(TARGETS dctcal-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(TARGETS dctcal_lib EXPORT dctcalTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/dctcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")

# CMake package: the exported target plus the dependencies found the way this build found them.
set(DCTCAL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dctcal)
install(EXPORT dctcalTargets NAMESPACE dctcal:: DESTINATION ${DCTCAL_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dctcalConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/dctcalConfig.cmake INSTALL_DESTINATION ${DCTCAL_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dctcalConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dctcalConfig.cmake ${PROJECT_BINARY_DIR}/dctcalConfigVersion.cmake
        DESTINATION ${DCTCAL_CMAKE_DIR})

# pkg-config: the library is static, so its dependencies go in the .private fields
# (pkg-config --static --libs dctcal). SUNDIALS ships no .pc file on Debian: its libraries
# are listed by name.
if(IS_ABSOLUTE ${CMAKE_INSTALL_LIBDIR} OR IS_ABSOLUTE ${CMAKE_INSTALL_INCLUDEDIR})
  message(FATAL_ERROR "dctcal.pc needs CMAKE_INSTALL_LIBDIR and CMAKE_INSTALL_INCLUDEDIR relative to the prefix")
endif()
file(RELATIVE_PATH DCTCAL_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(${PROJECT_SOURCE_DIR}/cmake/dctcal.pc.in ${PROJECT_BINARY_DIR}/dctcal.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/dctcal.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
