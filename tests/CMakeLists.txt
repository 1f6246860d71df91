find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(pavecloud-tests
  test_core.cpp
  test_crs.cpp
  test_xyz.cpp
  test_ply.cpp
  test_las.cpp
  test_pcd.cpp
  test_io.cpp
  test_cli.cpp
  test_invalid_points.cpp
  test_level.cpp
  test_raster.cpp
  test_registration.cpp
  test_synth.cpp
  test_synth_sensors.cpp
  test_wavelet.cpp
  test_cluster.cpp
  test_eval.cpp
  test_profile.cpp
  test_rut.cpp
  test_fpfh.cpp
  test_segmentation_eval.cpp
  test_stitch.cpp
  test_follow.cpp
  test_detect.cpp
  test_detect_sensors.cpp
  test_surface.cpp
  test_uav.cpp
  test_report.cpp
  test_report_gis.cpp
  test_report_html.cpp
  test_batch.cpp
)
target_link_libraries(pavecloud-tests PRIVATE pave::pavecloud pave::batch pave::synth pave::eval GTest::gtest_main)
target_include_directories(pavecloud-tests PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
target_compile_options(pavecloud-tests PRIVATE ${PAVE_WARNINGS})
target_precompile_headers(pavecloud-tests PRIVATE <gtest/gtest.h> ${PAVE_PRECOMPILED})
add_dependencies(pavecloud-tests pavecloud-cli)
# The command the CLI tests run, the committed reference outputs (tests/data) and the source tree
# (fuzz seeds, docs/report.schema.json), in a header only the tests that use them include (so the
# other test objects do not depend on where the tree is).
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/paths.hpp CONTENT "// Written by tests/CMakeLists.txt.
#pragma once
#define PAVE_CLI \"$<TARGET_FILE:pavecloud-cli>\"
#define PAVE_TEST_DATA \"${CMAKE_CURRENT_SOURCE_DIR}/data\"
#define PAVE_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\"
#define PAVE_MPIEXEC \"${MPIEXEC_EXECUTABLE}\"
")
# the batch tests run `mpirun -n 2` where it was found
if(MPI_CXX_FOUND AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(pavecloud-tests PRIVATE PAVE_HAVE_MPIEXEC)
endif()
target_include_directories(pavecloud-tests PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
# tbb::global_control for the thread-count tests
target_link_libraries(pavecloud-tests PRIVATE TBB::tbb)
# the report set's tests open its GIS files with GDAL
target_link_libraries(pavecloud-tests PRIVATE GDAL::GDAL)
gtest_discover_tests(pavecloud-tests DISCOVERY_TIMEOUT 60)

# The packaging itself: a consumer project finds the installed library.
add_test(NAME package.find_package
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DBINARY=${PROJECT_BINARY_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package-test -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run.cmake)

# The layers of docs/architecture.md: no module includes one above it, and the module picture there
# is the code's.
add_test(NAME Layers.EveryIncludeReachesDown
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DDOC=docs/architecture.md
          -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
# The check can fail: on three small trees, an include reaching up, a second header of a module and
# a module without its header.
foreach(fixture IN ITEMS upward stray headless)
  add_test(NAME Layers.Refuses.${fixture}
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/data/layers/${fixture}
            -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
endforeach()
set_tests_properties(Layers.Refuses.upward PROPERTIES
  PASS_REGULAR_EXPRESSION "bad.cpp: includes pave/pipeline.hpp \\(pipeline\\), a layer above core")
set_tests_properties(Layers.Refuses.stray PROPERTIES
  PASS_REGULAR_EXPRESSION "public header pave/rut.hpp names no module")
set_tests_properties(Layers.Refuses.headless PROPERTIES
  PASS_REGULAR_EXPRESSION "src/io: a module without its public header")
