# SPH-DEM coupling physics (no DEM-code specifics): a static library on top of the SPH core, its
# Python binding compiled into the core's `_core` module, and C++ unit tests.
add_library(sphdem_coupling STATIC src/sph_dem_coupling.cpp src/sphere_volume_kernel.cpp src/coupled_step.cpp
            src/coupled_step_loop.cpp)
target_include_directories(sphdem_coupling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sphdem_coupling PUBLIC sphdem_core)
target_compile_options(sphdem_coupling PRIVATE -O3)
# The per-step path does the Python path's arithmetic (sphdem/coupling/coupled_liquid.py) and gives its
# numbers bit for bit (tests/test_coupled_step.py): no fused multiply-adds, which numpy does not use. It
# is a few operations per sphere and sub-step, so this costs nothing measurable.
set_source_files_properties(src/coupled_step.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# sphdem._core gets the binding from here, so sph_module/ needs no coupling-specific build lines:
# bindings.cpp calls sphdem::coupling::bind_coupling(m) only when SPHDEM_WITH_COUPLING is defined, so
# the core's module also builds without coupling/. CMake >= 3.13 allows these on a target of another
# directory.
if(TARGET _core)
  target_sources(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/python/bind_coupling.cpp)
  target_link_libraries(_core PRIVATE sphdem_coupling)
  target_compile_definitions(_core PRIVATE SPHDEM_WITH_COUPLING)
endif()

add_executable(coupling_unit_tests ${CMAKE_SOURCE_DIR}/tests/cpp/coupling_unit_tests.cpp)
target_link_libraries(coupling_unit_tests PRIVATE sphdem_coupling)
add_test(NAME coupling_unit_tests COMMAND coupling_unit_tests)

# The MPI peer for YADE's FoamCoupling protocol (owned separately).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/yade/CMakeLists.txt)
  add_subdirectory(yade)
endif()

# The in-process LIGGGHTS backend (its fix style, error handling and Python module).
add_subdirectory(liggghts)
