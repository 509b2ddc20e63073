# SPDX-License-Identifier: MIT
# A project outside the dctcal tree that uses an installed dctcal through find_package
# (tests/install/run.sh configures it with CMAKE_PREFIX_PATH=the install prefix).
cmake_minimum_required(VERSION 3.20)
project(dctcal_consumer LANGUAGES C)
find_package(dctcal 0.1 REQUIRED)
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE dctcal::dctcal)
