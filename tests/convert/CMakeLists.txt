add_executable(hexmesh_convert_test convert_test.cc)
target_link_libraries(hexmesh_convert_test PRIVATE hexmesh::convert GTest::gtest_main)
target_compile_definitions(hexmesh_convert_test PRIVATE
  HEXMESH_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
hexmesh_warnings(hexmesh_convert_test)
gtest_discover_tests(hexmesh_convert_test TEST_PREFIX "convert." DISCOVERY_TIMEOUT 60)
