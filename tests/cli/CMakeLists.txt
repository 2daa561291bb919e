# End-to-end tests of the `hexmesh` CLI (cli_test.py, one ctest test per case), checked by
# the independent verifier tests/tools/verify_mesh.py.
if(NOT TARGET hexmesh_cli)
  return()
endif()

foreach(case IN ITEMS
    mesh_ecore mesh_single_box mesh_l_prism_x mesh_overlap mesh_bubble_only
    bad_base_size_negative bad_base_size_zero bad_nan bad_inverted_box bad_empty_box
    bad_body_outside bad_unknown_field bad_bowtie_outline bad_slanted_crossing
    bad_material_zero bad_unreadable_json bad_missing_file
    bad_cylinder_radius bad_surface_index bad_surface_nan
    file_path_resolution bad_file_format bad_file_missing bad_file_empty bad_file_truncated_stl
    bad_file_dxf_no_entities bad_file_dxf_layer bad_file_garbage_obj
    budget_tiny budget_ecore_small unwritable_dir quality_target bad_quality_target bad_attempt_threads thin_interval
    drm_roundtrip drm_bad_plane_count drm_bad_division_zero drm_bad_planes_out_of_order
    drm_bad_bounds_moved drm_bad_unknown_material)
  add_test(NAME cli.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.py
            --cli $<TARGET_FILE:hexmesh_cli>
            --work ${CMAKE_CURRENT_BINARY_DIR}/work/${case}
            ${case})
  set_tests_properties(cli.${case} PROPERTIES TIMEOUT 600 LABELS cli)
endforeach()
set_tests_properties(cli.mesh_ecore PROPERTIES TIMEOUT 1500)
