# Live-server tests: spawn the real semnav-server and talk HTTP/WebSocket to it.
if(TARGET semnav-server AND TARGET semnav_api_test_client AND SEMNAV_BUILD_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(SQLite3 REQUIRED)
  add_library(semnav_test_server_process STATIC server_process.cpp)
  target_include_directories(semnav_test_server_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(semnav_test_server_process PRIVATE
    SEMNAV_SERVER_PATH="$<TARGET_FILE:semnav-server>")
  # WaitSim reads the server's clock over HTTP.
  target_link_libraries(semnav_test_server_process PUBLIC Threads::Threads semnav_api_test_client
                        nlohmann_json::nlohmann_json)
  add_dependencies(semnav_test_server_process semnav-server)

  semnav_add_test(semnav_api_live_test
    SOURCES api_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client nlohmann_json::nlohmann_json)
  target_compile_definitions(semnav_api_live_test PRIVATE
    SEMNAV_OFFICE_WORLD="${PROJECT_SOURCE_DIR}/sim/worlds/office.json")
  add_dependencies(semnav_api_live_test semnav-server)
  # Hostile input: NaN/inf/huge/wrong-typed/unknown/deep/10 MB/invalid-UTF-8 bodies
  # and parameters on every endpoint; 4xx JSON errors, the server stays up, a label survives.
  semnav_add_test(semnav_hostile_input_test
    SOURCES hostile_input_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client nlohmann_json::nlohmann_json)
  add_dependencies(semnav_hostile_input_test semnav-server)
  # The HTTP layer against a hostile client: DNS rebinding, chunked framing,
  # silent and trickling connections, the e-stop through a flood, EMFILE, headers, static files.
  semnav_add_test(semnav_http_defense_live_test
    SOURCES http_defense_live_test.cpp
    LIBS semnav_test_server_process nlohmann_json::nlohmann_json)
  add_dependencies(semnav_http_defense_live_test semnav-server)
  # --robot replay end to end: the outdoor leg_tracker bag through the loop and the API.
  semnav_add_test(semnav_replay_live_test
    SOURCES replay_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client nlohmann_json::nlohmann_json)
  add_dependencies(semnav_replay_live_test semnav-server)
  # Real ROS maps (../shared/data/maps) with --map and --simulate-map: the served map, a go_to
  # pose planned on its free cells and driven to, bounded in sim time.
  semnav_add_test(semnav_map_live_test
    SOURCES map_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_mapio
         nlohmann_json::nlohmann_json)
  add_dependencies(semnav_map_live_test semnav-server)
  # A shared building frame: --map with a wrong --initial-pose holds the database writes until
  # POST /api/v1/initial_pose places the robot where its scans agree with the map; on a shared
  # PostgreSQL database a misplaced robot leaves the stored map as it was.
  semnav_add_test(semnav_frame_live_test
    SOURCES frame_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_mapio semnav_storage
         semnav_pg_test_server nlohmann_json::nlohmann_json)
  add_dependencies(semnav_frame_live_test semnav-server)
  # Durability: corrupt-file refusal and the SIGKILL crash test (~40 s).
  semnav_add_test(semnav_durability_test
    SOURCES durability_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_storage SQLite::SQLite3
         nlohmann_json::nlohmann_json)
  # The --db forms: SQLite path, postgresql:// URL, unknown schemes refused; a server on a
  # throw-away PostgreSQL server.
  semnav_add_test(semnav_fleet_live_test
    SOURCES fleet_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_storage semnav_pg_test_server
         nlohmann_json::nlohmann_json)
  add_dependencies(semnav_fleet_live_test semnav-server)
  # Robots on a PostgreSQL server that stops and starts: label writes queued in the outbox, a
  # SIGKILL while the database is away, the change feed reconnecting.
  semnav_add_test(semnav_fleet_outbox_live_test
    SOURCES fleet_outbox_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_storage semnav_pg_test_server
         nlohmann_json::nlohmann_json)
  add_dependencies(semnav_fleet_outbox_live_test semnav-server)
  # The application-level defences: blank token files, the token on a terminal only, health
  # without paths, a label-write flood on a locked database.
  semnav_add_test(semnav_app_security_live_test
    SOURCES app_security_live_test.cpp
    LIBS semnav_test_server_process semnav_api_test_client semnav_storage SQLite::SQLite3
         nlohmann_json::nlohmann_json)
  if(TARGET semnav_app_security_live_test)
    target_compile_definitions(semnav_app_security_live_test PRIVATE
      SEMNAV_SERVER_PATH="$<TARGET_FILE:semnav-server>")
    add_dependencies(semnav_app_security_live_test semnav-server)
  endif()
endif()

# The same suite through Prism's validating proxy (`prism proxy --errors openapi.yaml`): every
# request and response the tests make is checked against the contract (see api_live_test.cpp).
set(SEMNAV_PRISM ${PROJECT_SOURCE_DIR}/tests/contract/node_modules/.bin/prism)
# Needs tests/contract/node_modules (scripts/install_deps.sh --test); fails with that hint if not.
if(TARGET semnav_api_live_test)
  add_test(NAME api_contract_prism COMMAND semnav_api_live_test --gtest_brief=1)
  set_tests_properties(api_contract_prism PROPERTIES
    ENVIRONMENT "SEMNAV_PRISM=${SEMNAV_PRISM};SEMNAV_OPENAPI=${PROJECT_SOURCE_DIR}/openapi.yaml"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    # The whole suite (~2 min here); above WaitSim's 10 min wall-clock safety net, so a hang
    # fails with its message, not the timeout.
    TIMEOUT 1800)
endif()

# Token life cycle and access policy against the real binary (non-loopback bind, token file).
if(TARGET semnav-server AND TARGET semnav_api_test_client)
  semnav_add_test(semnav_security_live_test
    SOURCES security_live_test.cpp
    LIBS semnav_api_test_client nlohmann_json::nlohmann_json)
  if(TARGET semnav_security_live_test)
    target_compile_definitions(semnav_security_live_test PRIVATE
      SEMNAV_SERVER_PATH="$<TARGET_FILE:semnav-server>")
    add_dependencies(semnav_security_live_test semnav-server)
  endif()
endif()
