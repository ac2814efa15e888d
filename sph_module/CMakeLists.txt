# The SPH core: a static library with no DEM code, a thin pybind11 module, and C++ unit tests.
add_library(sphdem_core STATIC
  src/neighbour_list.cpp
  src/fluid_forces.cpp
  src/density_summation.cpp
  src/density_continuity.cpp
  src/dummy_boundary.cpp
  src/wall_contact.cpp
  src/time_step_control.cpp
  src/stability_check.cpp
  src/simulation.cpp
  src/fluid_model.cpp
  src/implicit_viscosity.cpp
  src/particle_shifting.cpp
  src/triangle_mesh.cpp
)
target_include_directories(sphdem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sphdem_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
# -fno-math-errno lets sqrt compile to one instruction; -ffinite-math-only stays off, so NaN checks work.
target_compile_options(sphdem_core PRIVATE -O3 -fno-math-errno)

# The extension is written next to the package sources so that `import sphdem` finds it
# through the .pth file that .ci/setup installs (an in-place, editable build).
pybind11_add_module(_core python/bindings.cpp)
target_link_libraries(_core PRIVATE sphdem_core)
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python/sphdem)

add_executable(sph_unit_tests ${CMAKE_SOURCE_DIR}/tests/cpp/sph_unit_tests.cpp)
target_link_libraries(sph_unit_tests PRIVATE sphdem_core)
add_test(NAME sph_unit_tests COMMAND sph_unit_tests)
