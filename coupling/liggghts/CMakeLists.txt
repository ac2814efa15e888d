# LIGGGHTS backend (Debian liggghts 3.8 headers + libliggghts): our fix style registered into a running
# instance, LIGGGHTS errors as exceptions, and the Python module sphdem.liggghts._liggghts. No SPH code:
# the liquid is reached through a callback. Skipped (with a message) when the headers are missing.
find_path(LIGGGHTS_INCLUDE_DIR lammps.h PATH_SUFFIXES liggghts)
find_library(LIGGGHTS_LIBRARY NAMES liggghts)
if(NOT LIGGGHTS_INCLUDE_DIR OR NOT LIGGGHTS_LIBRARY OR NOT TARGET pybind11::module)
  message(STATUS "LIGGGHTS backend: not built (libliggghts-dev not found)")
  return()
endif()
find_package(MPI REQUIRED COMPONENTS CXX)

pybind11_add_module(_liggghts bind_liggghts.cpp fix_sphdem_coupling.cpp style_registry.cpp error_to_exception.cpp
                     mesh_walls.cpp)
# LIGGGHTS' headers are not -Wall clean; they are system headers to us.
target_include_directories(_liggghts SYSTEM PRIVATE ${LIGGGHTS_INCLUDE_DIR})
# Only the plain C step entry (step_entry.h): the adapter links no sphdem code.
target_include_directories(_liggghts PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_link_libraries(_liggghts PRIVATE ${LIGGGHTS_LIBRARY} MPI::MPI_CXX Eigen3::Eigen)
set_target_properties(_liggghts PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_SOURCE_DIR}/sph_module/python/sphdem/liggghts)
