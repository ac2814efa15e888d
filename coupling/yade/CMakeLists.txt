# Fluid side of YADE's FoamCoupling protocol (no SPH code here).
# Standalone:        cmake -S coupling/yade -B build-peer && cmake --build build-peer -j1
# From a parent:     add_subdirectory(coupling/yade)   -> build/coupling/yade/yade_constant_force_peer
cmake_minimum_required(VERSION 3.16)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(sphdem_yade_peer LANGUAGES CXX)
  set(SPHDEM_YADE_PEER_STANDALONE ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  enable_testing()
else()
  set(SPHDEM_YADE_PEER_STANDALONE OFF)
endif()

find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)

add_library(sphdem_yade_peer STATIC foam_coupling_peer.cpp foam_coupling_peer.hpp)
target_include_directories(sphdem_yade_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(sphdem_yade_peer PUBLIC cxx_std_17)
target_link_libraries(sphdem_yade_peer PUBLIC MPI::MPI_CXX Threads::Threads)
# may end up inside a Python extension module of the parent project
set_target_properties(sphdem_yade_peer PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(sphdem_yade_peer PRIVATE -Wall -Wextra)
endif()

add_executable(yade_constant_force_peer yade_constant_force_peer.cpp)
target_link_libraries(yade_constant_force_peer PRIVATE sphdem_yade_peer)
# fixed place (tests look for <build>/coupling/yade/yade_constant_force_peer), whatever the
# parent sets as CMAKE_RUNTIME_OUTPUT_DIRECTORY
set_target_properties(yade_constant_force_peer PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# ctest: float 5 spheres for 300 steps against the gravity-cancelling peer (needs yade + mpirun).
find_program(SPHDEM_YADE_EXECUTABLE yade)
find_program(SPHDEM_MPIRUN_EXECUTABLE NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
set(_protocol_check ${CMAKE_CURRENT_SOURCE_DIR}/../../yade_scripts/protocol_check.py)
if(SPHDEM_YADE_EXECUTABLE AND SPHDEM_MPIRUN_EXECUTABLE AND EXISTS ${_protocol_check})
  add_test(NAME yade_foamcoupling_protocol
    COMMAND ${SPHDEM_MPIRUN_EXECUTABLE} --bind-to none -x OMP_WAIT_POLICY=PASSIVE
            -x PYTHONUNBUFFERED=1
            -n 1 ${SPHDEM_YADE_EXECUTABLE} -j1 -n -x ${_protocol_check}
                 --steps 300 --expect float --density 2500
            : -n 1 $<TARGET_FILE:yade_constant_force_peer> --density 2500 --timeout 10
              --startup-timeout 60)
  set_tests_properties(yade_foamcoupling_protocol PROPERTIES
    TIMEOUT 90 LABELS "yade;mpi"
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endif()

# Python binding for the SPH fluid program (only inside the sphdem build, where pybind11 is found).
if(NOT SPHDEM_YADE_PEER_STANDALONE AND TARGET pybind11::module)
  pybind11_add_module(_yade_peer bind_peer.cpp)
  target_link_libraries(_yade_peer PRIVATE sphdem_yade_peer)
  set_target_properties(_yade_peer PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_SOURCE_DIR}/sph_module/python/sphdem/yade)
endif()
