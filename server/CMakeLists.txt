# server/: the executables that wire core, sim, storage and api together.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(semnav_server_loop STATIC robot_loop.cpp robot_loop_commands.cpp robot_loop_semantic.cpp
  robot_loop_state.cpp people_pipeline.cpp sim_task_inputs.cpp
  mapping_worker.cpp map_write_gate.cpp camera_driver.cpp loop_stats.cpp)
target_include_directories(semnav_server_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(semnav_server_loop PRIVATE SEMNAV_VERSION="${PROJECT_VERSION}"
  PUBLIC SEMNAV_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
target_link_libraries(semnav_server_loop PUBLIC semnav_robot_sim semnav_sim semnav_core Threads::Threads)
target_include_directories(semnav_server_loop PUBLIC ${PROJECT_SOURCE_DIR}/api/include)
semnav_add_test(semnav_server_test SOURCES robot_loop_test.cpp robot_loop_robot_test.cpp loop_stats_test.cpp
  camera_driver_test.cpp map_write_gate_test.cpp
  LIBS semnav_server_loop)
# The command queue and the event history when the loop falls behind (a robot stalled on
# purpose; one test through the HTTP API).
if(TARGET semnav_api_test_client)
  semnav_add_test(semnav_server_queue_test SOURCES robot_loop_queue_test.cpp
    LIBS semnav_server_loop semnav_api semnav_api_test_client nlohmann_json::nlohmann_json)
endif()
# Motion safety: randomized people and goals through the robot loop, zero contacts.
semnav_add_test(semnav_safety_scenario_test SOURCES safety_scenario_test.cpp LIBS semnav_server_loop)
# Following the user through the office's open doors (the browser Fig. 3 flow without the
# browser): track losses and doorway stalls over seeds (SEMNAV_FOLLOW_DOOR_RUNS, default 6).
semnav_add_test(semnav_follow_door_scenario_test SOURCES follow_door_scenario_test.cpp
  LIBS semnav_server_loop)
semnav_add_test(semnav_follow_tour_scenario_test SOURCES follow_tour_scenario_test.cpp
  LIBS semnav_server_loop)
if(TARGET semnav_follow_door_scenario_test)
  target_compile_definitions(semnav_follow_door_scenario_test PRIVATE
    SEMNAV_SOURCE_ROOT="${PROJECT_SOURCE_DIR}")
endif()

add_executable(semnav-server main.cpp shared_landmarks.cpp shared_map_follower.cpp)
# The robot's landmark ids and the shared database's: two robots on one SQLite file.
semnav_add_test(semnav_shared_landmarks_test SOURCES shared_landmarks_test.cpp shared_landmarks.cpp
  LIBS semnav_storage semnav_core)
target_include_directories(semnav-server PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(semnav-server PRIVATE
  SEMNAV_VERSION="${PROJECT_VERSION}"
  SEMNAV_WEB_ROOT="${PROJECT_SOURCE_DIR}/web_client")
target_link_libraries(semnav-server PRIVATE semnav_server_loop semnav_robot_replay
  semnav_robot_live semnav_api semnav_sim semnav_storage semnav_mapio semnav_core Threads::Threads)

if(SEMNAV_BUILD_TESTS)
  # The command line: --help names the flags; a bad value exits non-zero.
  add_test(NAME semnav_server_help COMMAND semnav-server --help)
  set_tests_properties(semnav_server_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--world FILE.*--host.*--port.*--db FILE.*--realtime-factor.*--seed")
  add_test(NAME semnav_server_bad_flag COMMAND semnav-server --port 99999)
  set_tests_properties(semnav_server_bad_flag PROPERTIES WILL_FAIL TRUE)
  # A simulator flag with a real robot is refused, naming it.
  add_test(NAME semnav_server_ros_sim_flag COMMAND semnav-server --robot ros --world w.json)
  set_tests_properties(semnav_server_ros_sim_flag PROPERTIES
    PASS_REGULAR_EXPRESSION "--world is a simulator flag")
endif()
