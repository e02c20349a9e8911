# Live-server API test: spawns the real semnav-server and talks HTTP/WebSocket to it.
if(TARGET semnav-server AND TARGET semnav_api_test_client)
  find_package(nlohmann_json 3 REQUIRED)
  semnav_add_test(semnav_api_live_test
    SOURCES api_live_test.cpp
    LIBS semnav_api_test_client nlohmann_json::nlohmann_json)
  if(TARGET semnav_api_live_test)
    target_compile_definitions(semnav_api_live_test PRIVATE
      SEMNAV_SERVER_PATH="$<TARGET_FILE:semnav-server>")
    add_dependencies(semnav_api_live_test semnav-server)
  endif()
endif()
