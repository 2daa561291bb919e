# A short smoke run of the load test (bench/load_test.py, issue 5): 6 concurrent clients for
# 15 s against a real hexmesh-server on a free loopback port, mixed small/medium/large
# requests, some cancelled, some over the element budget. Fails on a crash, a status other
# than OK / CANCELLED (cancelled by the client) / RESOURCE_EXHAUSTED, a broken stream, the
# server's memory growing once warm, or a server not healthy afterwards. Label "load".
# The full run (16 clients, 2 minutes) is bench/load_test.sh; see bench/README.md.
if(NOT TARGET hexmesh_server)
  return()
endif()

add_test(NAME load.smoke
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/load_test.py
          --server $<TARGET_FILE:hexmesh_server>
          --clients 6 --seconds 15 --warmup 5
          --work ${CMAKE_CURRENT_BINARY_DIR}/work
          --json ${CMAKE_CURRENT_BINARY_DIR}/work/load_smoke.json)
set_tests_properties(load.smoke PROPERTIES TIMEOUT 120 LABELS load)
