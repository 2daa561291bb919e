# Tests of the meshing service: unit tests (stream/, the worker pool; security_unit_test.cc:
# the token compare and the TLS/token files)
# and end-to-end tests that start real hexmesh-server processes on free loopback ports and
# drive them with the `hexmesh` CLI and a Python client (server_test.py, one ctest test per
# case, label "server").
add_executable(hexmesh_server_tests server_unit_test.cc)
target_link_libraries(hexmesh_server_tests PRIVATE hexmesh::server hexmesh::stream hexmesh::convert GTest::gtest_main)
hexmesh_warnings(hexmesh_server_tests)
gtest_discover_tests(hexmesh_server_tests TEST_PREFIX "server." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server)
add_executable(hexmesh_security_tests security_unit_test.cc)
target_link_libraries(hexmesh_security_tests PRIVATE hexmesh::server hexmesh::stream GTest::gtest_main)
hexmesh_warnings(hexmesh_security_tests)
gtest_discover_tests(hexmesh_security_tests TEST_PREFIX "server." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server)

foreach(case IN ITEMS
    remote_equals_local big_mesh concurrent cancel deadline invalid_argument
    resource_exhausted sigterm python_client metrics_and_logs cli_usage)
  add_test(NAME server.e2e.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/server_test.py
            --cli $<TARGET_FILE:hexmesh_cli>
            --server $<TARGET_FILE:hexmesh_server>
            --work ${CMAKE_CURRENT_BINARY_DIR}/work/${case}
            ${case})
  set_tests_properties(server.e2e.${case} PROPERTIES TIMEOUT 180 LABELS server)
endforeach()

# TLS, mutual TLS and bearer tokens (security_test.py: certificates made with /usr/bin/openssl
# at test time) and balancing over replicas (replicas_test.py: 3 servers, round_robin, one
# SIGKILLed mid-run, max connection age); both use server_test.py's harness.
foreach(file_case IN ITEMS
    security:tls security:mtls security:token security:budgets_with_auth security:health_listen
    security:bad_flags
    replicas:round_robin replicas:kill_replica replicas:max_connection_age)
  string(REPLACE ":" ";" parts ${file_case})
  list(GET parts 0 file)
  list(GET parts 1 case)
  add_test(NAME server.${file}.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/${file}_test.py
            --cli $<TARGET_FILE:hexmesh_cli>
            --server $<TARGET_FILE:hexmesh_server>
            --work ${CMAKE_CURRENT_BINARY_DIR}/work/${file}.${case}
            ${case})
  set_tests_properties(server.${file}.${case} PROPERTIES TIMEOUT 300 LABELS server)
endforeach()
