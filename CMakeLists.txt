# coaldiff with CMake, beside the Makefile (which stays the README's way):
#   cmake -S . -B build-cmake && cmake --build build-cmake -j2 && ctest --test-dir build-cmake
#   cmake --install build-cmake --prefix /usr/local
# The library is an INTERFACE target, coaldiff::coaldiff: the include directory that
# holds coaldiff.h, dem.h, lbm.h and coaldiff/{geometry,vtk,png,svg}.h, and libm.
# Hosts use it by find_package(coaldiff CONFIG) after an install, or by
# add_subdirectory / FetchContent on the source tree (the examples and tests are then
# off unless COALDIFF_BUILD_EXAMPLES / COALDIFF_BUILD_TESTS say otherwise).
# The install also writes lib/pkgconfig/coaldiff.pc. tests/test_cmake.sh checks
# each route.
cmake_minimum_required(VERSION 3.14)
project(coaldiff VERSION 0.1.0 LANGUAGES C)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(coaldiff_top ON)
else()
  set(coaldiff_top OFF)
endif()
option(COALDIFF_BUILD_EXAMPLES "build the example programs" ${coaldiff_top})
option(COALDIFF_BUILD_TESTS "build the tests (ctest runs them)" ${coaldiff_top})
option(COALDIFF_INSTALL "install the headers, the CMake package and coaldiff.pc" ON)

# The support headers a host installs (examples/support): in the build tree they are
# copied to <build>/include/coaldiff, so that <coaldiff/geometry.h> works there as it
# does installed.
set(COALDIFF_HEADERS coaldiff.h dem.h lbm.h)
set(COALDIFF_SUPPORT_HEADERS geometry.h vtk.h png.h svg.h)
foreach(h IN LISTS COALDIFF_SUPPORT_HEADERS)
  configure_file(examples/support/${h} ${CMAKE_CURRENT_BINARY_DIR}/include/coaldiff/${h} COPYONLY)
endforeach()

add_library(coaldiff INTERFACE)
add_library(coaldiff::coaldiff ALIAS coaldiff)
target_include_directories(coaldiff INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(coaldiff INTERFACE c_std_99)
if(NOT WIN32)
  target_link_libraries(coaldiff INTERFACE m)
endif()

if(COALDIFF_BUILD_EXAMPLES OR COALDIFF_BUILD_TESTS)
  set(CMAKE_C_STANDARD 99)
  set(CMAKE_C_STANDARD_REQUIRED ON)
  set(CMAKE_C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    # the Makefile's CFLAGS (-O2, asserts on) unless a build type is given
    set(coaldiff_warnings -Wall -Wextra -Wpedantic)
    if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
      list(APPEND coaldiff_warnings -O2)
    endif()
  endif()
endif()

# The example programs, beside each other in the build directory (the test scripts
# take that directory, as they take the Makefile's BUILD).
set(COALDIFF_EXAMPLES sheet cylinder minimal crush crush_fluid dp_cost calibrate laguerre drag_array crush3d crush3d_fluid)
if(COALDIFF_BUILD_EXAMPLES OR COALDIFF_BUILD_TESTS)
  foreach(e IN LISTS COALDIFF_EXAMPLES)
    add_executable(${e} examples/${e}.c)
  endforeach()
  add_executable(tradeoff examples/tradeoff.c examples/tradeoff_float.c)
  add_executable(tradeoff_fluid examples/tradeoff_fluid.c examples/tradeoff_fluid_float.c)
  foreach(e IN LISTS COALDIFF_EXAMPLES ITEMS tradeoff tradeoff_fluid)
    target_link_libraries(${e} PRIVATE coaldiff::coaldiff)
    target_compile_options(${e} PRIVATE ${coaldiff_warnings})
    set_target_properties(${e} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endforeach()
endif()

if(COALDIFF_BUILD_TESTS)
  enable_testing()
  # GSL: the tests that compare with it; without GSL they are left out with a message.
  find_package(GSL)
  find_package(OpenMP COMPONENTS C)
  set(coaldiff_gsl_tests test_coaldiff test_cylinder test_cells test_dem_mechanics test_extremes_mech)
  set(coaldiff_plain_tests test_coaldiff_float test_coaldiff_faults test_integrators test_extremes test_dem
      test_geometry test_lbm test_lbm_float test_lbm_ibb test_cells_float test_packings test_determinism
      test_writers test_dem3d test_checkpoint test_dem_domain test_dem_domain_float test_lbm_halo
      test_lbm_halo_float test_lbm3d test_lbm3d_float test_lbm3d_coupling)
  set(coaldiff_omp_tests test_coaldiff_threads test_lbm_omp)
  set(coaldiff_tests ${coaldiff_plain_tests} ${coaldiff_omp_tests})
  # the distributed runs' test: two ranks in two threads
  find_package(Threads)
  if(Threads_FOUND)
    list(APPEND coaldiff_tests test_coaldiff_ghosts)
  endif()
  if(GSL_FOUND)
    list(APPEND coaldiff_tests ${coaldiff_gsl_tests})
  else()
    message(STATUS "coaldiff: GSL not found: ${coaldiff_gsl_tests} are not built (apt-get install libgsl-dev)")
  endif()
  foreach(t IN LISTS coaldiff_tests)
    add_executable(${t} tests/${t}.c)
    target_link_libraries(${t} PRIVATE coaldiff::coaldiff)
    target_compile_options(${t} PRIVATE ${coaldiff_warnings})
    set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    if(t IN_LIST coaldiff_gsl_tests)
      target_link_libraries(${t} PRIVATE GSL::gsl GSL::gslcblas)
    endif()
    if(t STREQUAL test_coaldiff_ghosts)
      target_link_libraries(${t} PRIVATE Threads::Threads)
    endif()
    if(t IN_LIST coaldiff_omp_tests AND OpenMP_C_FOUND)
      target_link_libraries(${t} PRIVATE OpenMP::OpenMP_C)
    endif()
    add_test(NAME ${t} COMMAND ${t} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${t} PROPERTIES LABELS unit)
  endforeach()
  # The scripts of make test, on this build directory's programs.
  set(coaldiff_scripts test_examples test_examples_crush test_examples_cells test_config test_geometry_examples
      test_restart test_vtk_readback test_crush3d test_crush3d_io test_crush3d_fluid)
  if(GSL_FOUND)
    list(APPEND coaldiff_scripts test_threads)
  endif()
  foreach(s IN LISTS coaldiff_scripts)
    add_test(NAME ${s} COMMAND sh tests/${s}.sh ${CMAKE_CURRENT_BINARY_DIR} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${s} PROPERTIES LABELS scripts FAIL_REGULAR_EXPRESSION "[1-9][0-9]* failed$")
  endforeach()
endif()

if(COALDIFF_INSTALL)
  install(FILES ${COALDIFF_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  foreach(h IN LISTS COALDIFF_SUPPORT_HEADERS)
    install(FILES examples/support/${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/coaldiff)
  endforeach()
  install(TARGETS coaldiff EXPORT coaldiffTargets)
  install(EXPORT coaldiffTargets NAMESPACE coaldiff:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coaldiff)
  configure_package_config_file(cmake/coaldiffConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/coaldiffConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coaldiff)
  # header-only: the version file must not depend on the architecture it was made on
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/coaldiffConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/coaldiffConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/coaldiffConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coaldiff)
  # relocatable: the prefix is found from where the .pc file lies (cmake --install --prefix P works)
  file(RELATIVE_PATH coaldiff_pc_up /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
  string(REGEX REPLACE "/$" "" coaldiff_pc_up "${coaldiff_pc_up}")
  configure_file(cmake/coaldiff.pc.in ${CMAKE_CURRENT_BINARY_DIR}/coaldiff.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/coaldiff.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
