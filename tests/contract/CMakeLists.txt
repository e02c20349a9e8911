# The API contract: openapi.yaml linted with Redocly's recommended-strict rules (redocly.yaml).
# Needs tests/contract/node_modules (scripts/install_deps.sh --test). The Prism run of the live
# API suite is registered in tests/api (api_contract_prism).
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME api_contract_lint
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.bin/redocly lint
      ${PROJECT_SOURCE_DIR}/openapi.yaml --config ${CMAKE_CURRENT_SOURCE_DIR}/redocly.yaml
      --format stylish
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(api_contract_lint PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "REDOCLY_TELEMETRY=off;REDOCLY_SUPPRESS_UPDATE_NOTICE=true"
    PASS_REGULAR_EXPRESSION "Your API description is valid")
else()
  message(STATUS "node not found: api_contract_lint disabled")
endif()

# The curl sessions of docs/api.md, verbatim, against a live server behind Prism
# (readme_curl.test.mjs; docs_lint checks that the page's console blocks name this test).
if(NODE_EXECUTABLE AND TARGET semnav-server)
  add_test(NAME api_readme_curl
    COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_curl.test.mjs
      --server $<TARGET_FILE:semnav-server> --doc ${PROJECT_SOURCE_DIR}/docs/api.md
      --prism ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.bin/prism --spec ${PROJECT_SOURCE_DIR}/openapi.yaml
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # Each command is bounded in the server's sim time (readme_curl.test.mjs kCommandSimS); the
  # wall-clock nets only catch a hung server (2 min without sim time passing) or a Prism that
  # never starts (5 min); ~20 s of sim time.
  set_tests_properties(api_readme_curl PROPERTIES
    TIMEOUT 900
    PASS_REGULAR_EXPRESSION "readme_curl: [1-9][0-9]* passed, 0 failed")
endif()

# openapi.yaml against the router both ways: every path x method answered as the spec says (405
# with the spec's methods in Allow otherwise), every router path, sub-resource and error code in
# the spec (routes.test.mjs).
if(NODE_EXECUTABLE AND TARGET semnav-server)
  add_test(NAME api_contract_routes
    COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/routes.test.mjs
      --server $<TARGET_FILE:semnav-server> --spec ${PROJECT_SOURCE_DIR}/openapi.yaml
      --src ${PROJECT_SOURCE_DIR}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(api_contract_routes PROPERTIES
    TIMEOUT 120
    PASS_REGULAR_EXPRESSION "routes: [1-9][0-9]* passed, 0 failed")
endif()

# The WebSocket stream's messages against the StateMessage / EventMessage schemas (stream.test.mjs;
# Node 20 has WebSocket behind --experimental-websocket).
if(NODE_EXECUTABLE AND TARGET semnav-server)
  add_test(NAME api_contract_stream
    COMMAND ${NODE_EXECUTABLE} --experimental-websocket --no-warnings
      ${CMAKE_CURRENT_SOURCE_DIR}/stream.test.mjs
      --server $<TARGET_FILE:semnav-server> --spec ${PROJECT_SOURCE_DIR}/openapi.yaml
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # Its waits are in sim time; their wall-clock net (live_server.mjs kHangMs, 2 min without sim
  # time passing) only catches a hung server, and stays under the TIMEOUT.
  set_tests_properties(api_contract_stream PROPERTIES
    TIMEOUT 300
    PASS_REGULAR_EXPRESSION "stream: [1-9][0-9]* passed, 0 failed")
endif()
