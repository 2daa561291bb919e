# End-to-end tests of boundary fitting (issue 4: curved, slanted and CAD bodies), label
# "fitting": fit_test.py, one ctest test per case, checked by the independent verifier
# tests/tools/verify_mesh.py --fit-spec; and the verifier's fitted-geometry self-tests.
add_test(NAME fitting.geometry_selftest
  COMMAND /usr/bin/python3 -m unittest -v test_fit_geometry
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(fitting.geometry_selftest PROPERTIES TIMEOUT 120 LABELS fitting
  ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)

if(NOT TARGET hexmesh_cli)
  return()
endif()

set(_fit_server_arg)
if(TARGET hexmesh_server)
  set(_fit_server_arg --server $<TARGET_FILE:hexmesh_server>)
endif()
foreach(case IN ITEMS
    team7_primitives team7_dxf team7_dxf_server team7_stl cylinder tilted_cylinder sphere_stl wedge dxf_inserts thin_layer
    inverted_surface bad_open_surface bad_self_intersecting bad_nan bad_nan_stl bad_huge
    bad_huge_cylinder bad_dxf_no_entities bad_truncated_stl bad_empty_file
    server_invalid_argument)
  add_test(NAME fitting.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/fit_test.py
            --cli $<TARGET_FILE:hexmesh_cli> ${_fit_server_arg}
            --work ${CMAKE_CURRENT_BINARY_DIR}/work/${case}
            ${case})
  set_tests_properties(fitting.${case} PROPERTIES TIMEOUT 300 LABELS fitting)
endforeach()
if(NOT TARGET hexmesh_server)
  set_tests_properties(fitting.server_invalid_argument fitting.team7_dxf_server PROPERTIES DISABLED TRUE)
endif()
