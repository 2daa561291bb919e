# Self-tests of the independent mesh verifier (tests/tools/verify_mesh.py).
add_test(NAME tools.verify_mesh_selftest
  COMMAND /usr/bin/python3 -m unittest -v test_verify_mesh
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(tools.verify_mesh_selftest PROPERTIES TIMEOUT 300 ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
