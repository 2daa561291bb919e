# Unit tests of hexmesh_core, one file per core source they exercise.
add_executable(hexmesh_core_tests
  check_surface_test.cpp
  closest_on_segment_test.cpp
  curvature_sizing_test.cpp
  edge_slide_test.cpp
  exact_volumes_test.cpp
  fit_boundaries_test.cpp
  in_order_attempts_test.cpp
  improve_quality_test.cpp
  mesh_checks.cpp
  node_worst_jacobian_test.cpp
  pipeline_test.cpp
  plan_refinement_test.cpp
  quality_test.cpp
  recognize_shapes_test.cpp
  restore_feature_nodes_test.cpp
  solid_index_test.cpp
  tessellate_test.cpp
  thin_parts_test.cpp
  transition_templates_test.cpp
  untangle_energy_test.cpp
  validate_model_test.cpp
)
target_link_libraries(hexmesh_core_tests PRIVATE hexmesh::core GTest::gtest GTest::gtest_main)
hexmesh_warnings(hexmesh_core_tests)
include(GoogleTest)
gtest_discover_tests(hexmesh_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)
