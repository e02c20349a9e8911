# Google Benchmark programs: speed is measured here, never with timed assertions in tests.
# Run: ./build/bench/<name> (see docs/operations.md, "Benchmarks").
function(semnav_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark benchmark::benchmark_main)
endfunction()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim_bench.cpp)
  semnav_add_bench(semnav_sim_bench SOURCES sim_bench.cpp LIBS semnav_sim semnav_core)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mapping_bench.cpp)
  # Plane front end vs PCL's plain pipeline on the shared PCD clouds, and line extraction on a
  # simulated scan. PCL stays private to this program (as for semnav_core and semnav-eval).
  find_package(PCL REQUIRED COMPONENTS common features segmentation io)
  semnav_add_bench(semnav_mapping_bench SOURCES mapping_bench.cpp
                   LIBS semnav_core semnav_sim ${PCL_LIBRARIES})
  target_include_directories(semnav_mapping_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(semnav_mapping_bench PRIVATE
                             SEMNAV_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/frontend_bench.cpp)
  # The whole mapping front end per keyframe (signs, planes, lines, SLAM) on simulated frames.
  semnav_add_bench(semnav_frontend_bench SOURCES frontend_bench.cpp LIBS semnav_sim semnav_core)
  target_compile_definitions(semnav_frontend_bench PRIVATE SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/follow_bench.cpp)
  semnav_add_bench(semnav_follow_bench SOURCES follow_bench.cpp LIBS semnav_core)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/people_bench.cpp)
  semnav_add_bench(semnav_people_bench SOURCES people_bench.cpp LIBS semnav_sim semnav_core)
  target_compile_definitions(semnav_people_bench PRIVATE SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/slam_bench.cpp)
  semnav_add_bench(semnav_slam_bench SOURCES slam_bench.cpp LIBS semnav_core)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nav_bench.cpp)
  # Grid A* vs Boost Graph Library astar_search (BGL is header-only; Boost stays out of core).
  find_package(Boost 1.74 REQUIRED)
  semnav_add_bench(semnav_nav_bench SOURCES nav_bench.cpp LIBS semnav_core Boost::headers)
  target_compile_definitions(semnav_nav_bench PRIVATE
                             SEMNAV_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dwa_bench.cpp)
  semnav_add_bench(semnav_dwa_bench SOURCES dwa_bench.cpp LIBS semnav_sim semnav_core)
  target_compile_definitions(semnav_dwa_bench PRIVATE SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gesture_bench.cpp)
  # Pointing target estimation, detector and the simulated user's arm solve.
  semnav_add_bench(semnav_gesture_bench SOURCES gesture_bench.cpp LIBS semnav_sim semnav_core)
  target_compile_definitions(semnav_gesture_bench PRIVATE SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/object_bench.cpp)
  # Object labeling (paper 4.3): SegmentObjects / DescribeObject on a simulated lab-table frame.
  semnav_add_bench(semnav_object_bench SOURCES object_bench.cpp LIBS semnav_sim semnav_core)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/signs_bench.cpp)
  # Door signs (paper 3.2): detector pyramid, Tesseract reading, the observer step.
  semnav_add_bench(semnav_signs_bench SOURCES signs_bench.cpp LIBS semnav_sim semnav_core)
  target_compile_definitions(semnav_signs_bench PRIVATE SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros_live_bench.cpp AND TARGET semnav_robot_live)
  # The live ROS robot (--robot ros): its cost on the robot loop's thread (Publish, the tick's
  # calls) and on its publisher thread (building and serializing the messages; C++17).
  semnav_add_bench(semnav_ros_live_bench SOURCES ros_live_bench.cpp LIBS semnav_robot_live)
  semnav_add_bench(semnav_ros_msgs_bench SOURCES ros_msgs_bench.cpp LIBS semnav_ros_live)
  set_target_properties(semnav_ros_msgs_bench PROPERTIES CXX_STANDARD 17)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fleet_bench.cpp AND TARGET semnav_pg_test_server)
  # N robots writing to one PostgreSQL database (a throw-away server of its own): capacity in
  # keyframe transactions per second and a label's latency to another robot's change feed. Its
  # own main() starts the server and checks afterwards that no committed write was lost.
  add_executable(semnav_fleet_bench fleet_bench.cpp)
  target_link_libraries(semnav_fleet_bench PRIVATE semnav_storage semnav_pg_test_server
                        benchmark::benchmark)
  # A short run in CTest checks what the load test can lose (every committed upsert in the row
  # versions, every label announced), never its speed.
  add_test(NAME semnav_fleet_load
    COMMAND semnav_fleet_bench
      "--benchmark_filter=BM_KeyframeWrites/.*threads:16|BM_LabelToOtherRobot/16"
      --benchmark_min_time=1)
  set_tests_properties(semnav_fleet_load PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
