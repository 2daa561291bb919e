# hexmesh_core: the meshing engine, pure C++ on Eigen (no protobuf, gRPC, files or log sinks).
add_library(hexmesh_core
  body_geometry.cpp
  bubbles.cpp
  build_mesh.cpp
  check_surface.cpp
  curvature_sizing.cpp
  exact_volumes.cpp
  extrusion.cpp
  fit_boundaries.cpp
  fit_extruded.cpp
  fit_pillows.cpp
  fit_surface.cpp
  fit_untangle.cpp
  generate_mesh.cpp
  improve_quality.cpp
  node_worst_jacobian.cpp
  plan_refinement.cpp
  quality.cpp
  recognize_shapes.cpp
  restore_feature_nodes.cpp
  result.cpp
  solids.cpp
  solid_index.cpp
  tessellate.cpp
  thin_parts.cpp
  transition_templates.cpp
  triangulate_polygon.cpp
  untangle_energy.cpp
  validate_model.cpp
)
add_library(hexmesh::core ALIAS hexmesh_core)
target_include_directories(hexmesh_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hexmesh_core PUBLIC Eigen3::Eigen Threads::Threads)
target_compile_features(hexmesh_core PUBLIC cxx_std_17)
hexmesh_warnings(hexmesh_core)
