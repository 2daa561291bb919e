# Deployment tests (deploy/): the container image built and run for real with podman, and
# the Kubernetes manifests rendered and validated offline.
#   ctest -L container   deploy/test-container.sh (minutes: see README.md, "Deployment")
#   ctest -L k8s         kubectl kustomize + schema checks (node modules from tests/deploy/npm)
# Each skips (ctest "Skipped") when its tools are missing from the machine.

if(TARGET hexmesh_cli)
  add_test(NAME deploy.container
    COMMAND ${PROJECT_SOURCE_DIR}/deploy/test-container.sh --cli $<TARGET_FILE:hexmesh_cli>)
  # Cold (no base image, no layer cache) it debootstraps, installs the build packages in the
  # image and compiles everything there: about a quarter of an hour on 2 cores.
  set_tests_properties(deploy.container PROPERTIES
    LABELS container TIMEOUT 3000 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()

set(k8s_work ${CMAKE_CURRENT_BINARY_DIR}/k8s)
set(k8s_check ${CMAKE_CURRENT_SOURCE_DIR}/check-k8s.sh --work ${k8s_work})
add_test(NAME deploy.k8s_install COMMAND ${k8s_check} install)
add_test(NAME deploy.k8s_render COMMAND ${k8s_check} render)
add_test(NAME deploy.k8s_rejects_mistakes COMMAND ${k8s_check} negative)
set_tests_properties(deploy.k8s_install PROPERTIES
  LABELS k8s TIMEOUT 600 SKIP_RETURN_CODE 77 FIXTURES_SETUP k8s_node_modules)
set_tests_properties(deploy.k8s_render deploy.k8s_rejects_mistakes PROPERTIES
  LABELS k8s TIMEOUT 300 SKIP_RETURN_CODE 77 FIXTURES_REQUIRED k8s_node_modules)
