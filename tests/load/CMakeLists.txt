# Load test: a bounded Beast load client against the live server. semnav_load is the
# 60 s measurement (docs/operations.md "Load test"); semnav_load_smoke is the ~10 s CTest variant.
if(TARGET semnav-server AND TARGET semnav_test_server_process AND TARGET semnav_api_test_client
   AND SEMNAV_BUILD_TESTS)
  find_package(Boost 1.74 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_library(semnav_load_client STATIC load_client.cpp scenario.cpp)
  target_include_directories(semnav_load_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                             ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(semnav_load_client PUBLIC semnav_api_test_client
                        nlohmann_json::nlohmann_json Threads::Threads
                        PRIVATE semnav_test_server_process Boost::headers)

  add_executable(semnav_load load_main.cpp)
  target_link_libraries(semnav_load PRIVATE semnav_load_client semnav_test_server_process)
  add_dependencies(semnav_load semnav-server)

  add_executable(semnav_load_smoke_test load_smoke_test.cpp)
  target_link_libraries(semnav_load_smoke_test PRIVATE semnav_load_client
                        semnav_test_server_process GTest::gtest GTest::gtest_main)
  add_dependencies(semnav_load_smoke_test semnav-server)
  target_compile_definitions(semnav_load_smoke_test PRIVATE
    SEMNAV_LOAD_ARTIFACTS="${PROJECT_BINARY_DIR}/test-artifacts/load")
  add_test(NAME semnav_load_smoke COMMAND semnav_load_smoke_test
           --gtest_filter=LoadSmoke.FiftySubscribersAndRestWhileFollowing)
  set_tests_properties(semnav_load_smoke PROPERTIES TIMEOUT 180)
  # The soak, short: 90 s of the load while following, RSS after the first 30 s grows
  # < 10 %. The 10-minute soak: SEMNAV_SOAK_S=600 SEMNAV_SOAK_WARMUP_S=60 (docs/operations.md).
  add_test(NAME semnav_load_soak_short COMMAND semnav_load_smoke_test
           --gtest_filter=LoadSmoke.SoakMemoryFlatAfterTheWarmUp)
  set_tests_properties(semnav_load_soak_short PROPERTIES TIMEOUT 400)
  # The robot loop keeping its 25 ms period under the load (p99 < 50 ms, max < 250 ms), run as a
  # robot runs it: camera frames rendered on the camera-driver thread (sim camera exposures; the
  # render was ~60% of a follow tick's CPU on the loop thread) and the loop under SCHED_FIFO
  # (--loop-priority 20). Skipped (reported as such) where SCHED_FIFO is refused. Measured on the
  # shared 2-core machine: see docs/operations.md "Load test".
  add_test(NAME semnav_load_loop_rate COMMAND semnav_load_smoke_test
           --gtest_filter=LoadSmoke.RobotLoopKeepsItsRate)
  set_tests_properties(semnav_load_loop_rate PROPERTIES TIMEOUT 180
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  # The same without real-time scheduling (--loop-priority 0, --io-nice 10), where a robot
  # computer refuses SCHED_FIFO: the rate at least half of the loop's fair share of the machine
  # (cores / load average, over its CPU per tick) or of nominal, if lower.
  add_test(NAME semnav_load_loop_rate_normal COMMAND semnav_load_smoke_test
           --gtest_filter=LoadSmoke.RobotLoopKeepsItsRateWithoutRealTime)
  set_tests_properties(semnav_load_loop_rate_normal PROPERTIES TIMEOUT 180)
endif()
