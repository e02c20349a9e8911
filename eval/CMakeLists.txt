# eval/: semnav-eval, the experiment harness (docs/experiments.md). Each experiment runs the
# simulator or a recorded dataset through core and the robot loop, writes DIR/NAME.json and PNG
# plots, and exits 0 only if its checks pass.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_executable(semnav-eval
  main.cpp
  experiments.cpp
  plot.cpp
  scripted_driver.cpp
  smoke.cpp
  slam.cpp
  follow.cpp
  train_detectors.cpp
  legs.cpp
  planes.cpp
  movingai.cpp
  planner.cpp
  pointing.cpp
  pointing_scene.cpp
  train_pointing.cpp
  pointing_population.cpp
  sign_tour.cpp
  train_signs.cpp
  signs.cpp
  context.cpp
  tracking.cpp)
# Sources include "eval/..." from the project root; world files and config from the source tree.
target_include_directories(semnav-eval PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(semnav-eval PRIVATE SEMNAV_VERSION="${PROJECT_VERSION}"
  SEMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMNAV_FOLLOW_ROOT="${PROJECT_SOURCE_DIR}")
target_link_libraries(semnav-eval PRIVATE semnav_server_loop semnav_sim semnav_core
  nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(semnav-eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# Real laser bags (`legs`, `tracking`): Debian's ROS 1 rosbag_storage (its CMake config runs
# Debian's python: the top-level CMakeLists sets PYTHON_EXECUTABLE).
find_package(rosbag_storage REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
# The ROS 1 message headers need C++17 (std::allocator<void>::rebind is gone in C++20).
add_library(semnav_eval_bag STATIC legs_bag.cpp)
set_target_properties(semnav_eval_bag PROPERTIES CXX_STANDARD 17)
target_include_directories(semnav_eval_bag PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(semnav_eval_bag SYSTEM PRIVATE ${rosbag_storage_INCLUDE_DIRS}
  ${sensor_msgs_INCLUDE_DIRS} ${geometry_msgs_INCLUDE_DIRS} ${nav_msgs_INCLUDE_DIRS})
target_link_libraries(semnav_eval_bag PRIVATE ${rosbag_storage_LIBRARIES} ${sensor_msgs_LIBRARIES}
  ${geometry_msgs_LIBRARIES} ${nav_msgs_LIBRARIES} rostime roscpp_serialization cpp_common)
target_link_libraries(semnav-eval PRIVATE semnav_eval_bag)
# The reader on a bag the test writes (C++17 too, for the message headers).
semnav_add_test(semnav_eval_bag_test SOURCES legs_bag_test.cpp LIBS semnav_eval_bag
  ${rosbag_storage_LIBRARIES} ${sensor_msgs_LIBRARIES} ${geometry_msgs_LIBRARIES}
  ${nav_msgs_LIBRARIES} rostime roscpp_serialization cpp_common)
if(TARGET semnav_eval_bag_test)
  set_target_properties(semnav_eval_bag_test PROPERTIES CXX_STANDARD 17)
  target_include_directories(semnav_eval_bag_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(semnav_eval_bag_test SYSTEM PRIVATE ${rosbag_storage_INCLUDE_DIRS}
    ${sensor_msgs_INCLUDE_DIRS} ${geometry_msgs_INCLUDE_DIRS} ${nav_msgs_INCLUDE_DIRS})
endif()

# CLEAR-MOT scoring and the label CSV (`tracking`), with its unit test.
add_library(semnav_eval_mot STATIC clear_mot.cpp)
target_include_directories(semnav_eval_mot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(semnav_eval_mot PUBLIC semnav_core)
target_link_libraries(semnav-eval PRIVATE semnav_eval_mot)
semnav_add_test(semnav_eval_clear_mot_test SOURCES clear_mot_test.cpp LIBS semnav_eval_mot)

# The object separation test's expected outcome by numerical integration (`pointing`), with its
# unit test.
add_library(semnav_eval_pointing_prediction STATIC pointing_prediction.cpp)
target_include_directories(semnav_eval_pointing_prediction PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(semnav_eval_pointing_prediction PUBLIC semnav_core)
target_link_libraries(semnav-eval PRIVATE semnav_eval_pointing_prediction)
semnav_add_test(semnav_eval_pointing_prediction_test SOURCES pointing_prediction_test.cpp
  LIBS semnav_eval_pointing_prediction)

# PCD loading for `planes` (PCL io only here; core takes plain point vectors).
find_package(PCL REQUIRED COMPONENTS common io)
target_link_libraries(semnav-eval PRIVATE ${PCL_LIBRARIES})
target_include_directories(semnav-eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

# Plane front end on simulated office frames against the world geometry.
semnav_add_test(semnav_mapping_scenario_test SOURCES plane_scenario_test.cpp
  LIBS semnav_sim semnav_core)

if(NOT SEMNAV_BUILD_TESTS)
  return()
endif()

set(EVAL_OUT ${PROJECT_BINARY_DIR}/test-artifacts)
set(SHARED_DATA ${PROJECT_SOURCE_DIR}/../shared/data)

add_test(NAME semnav_eval_list COMMAND semnav-eval --list)
set_tests_properties(semnav_eval_list PROPERTIES PASS_REGULAR_EXPRESSION "smoke")
# The simulator end to end with every sensor: speed and odometry drift.
add_test(NAME semnav_eval_smoke COMMAND semnav-eval smoke --quick --out ${EVAL_OUT}/eval)
# Laser people detectors: the full training run (seed 1, ~10 s of CPU) checked on held-out
# simulated scans, and writing the shipped config/people_detectors.txt byte for byte.
add_test(NAME semnav_eval_train_detectors
  COMMAND semnav-eval train-detectors --out ${EVAL_OUT}/eval-train-detectors)
# Person following, Table 1 (2 subjects, 1 lap).
add_test(NAME semnav_eval_follow_quick
  COMMAND semnav-eval follow --quick --out ${EVAL_OUT}/eval-follow)
# Graph SLAM on the office loop (~50 s on 2 shared cores).
add_test(NAME semnav_eval_slam_quick COMMAND semnav-eval slam --quick --out ${EVAL_OUT}/eval-slam)
set_tests_properties(semnav_eval_slam_quick PROPERTIES TIMEOUT 300)
# Human-aware planner, Fig. 13: the three route choices as four people regroup.
add_test(NAME semnav_eval_planner COMMAND semnav-eval planner --quick --out ${EVAL_OUT}/eval)

# Leg classifier on leg_tracker's real bags, leave one bag out; exit 77 = skipped when the data
# is absent. Its targets (held-out recall >= 0.8 at <= 0.1 FP/scan) are open and reported in
# legs.json as targets; the checks hold the measured figures (docs/experiments.md, "Legs on real
# laser data"), so a worse detector fails.
set(LASER_DIR ${SHARED_DATA}/laser)
add_test(NAME semnav_eval_legs
  COMMAND sh -c "test -f '${LASER_DIR}/negative_2_neg.bag' || exit 77; exec \"$0\" legs --out '${EVAL_OUT}/eval' --bag '${LASER_DIR}/positive_1_extracted_pos.bag' --bag '${LASER_DIR}/positive_2_extracted_pos.bag' --bag '${LASER_DIR}/positive_3_extracted_pos.bag' --bag '${LASER_DIR}/positive_4_extracted_pos.bag' --bag '${LASER_DIR}/negative_2_neg.bag'"
          $<TARGET_FILE:semnav-eval>)
set_tests_properties(semnav_eval_legs PROPERTIES TIMEOUT 600)
# The shipped config/legs_forest.yml.gz is reproducible byte for byte: train-legs on the four
# positive bags (its default) must write it exactly (~20 s); 77 = the bags are absent.
add_test(NAME semnav_eval_train_legs
  COMMAND sh -c "for b in \"$@\"; do test -f \"$b\" || exit 77; done; exec \"$0\" train-legs --out '${EVAL_OUT}/eval-train-legs'"
          $<TARGET_FILE:semnav-eval> ${LASER_DIR}/positive_1_extracted_pos.bag ${LASER_DIR}/positive_2_extracted_pos.bag
          ${LASER_DIR}/positive_3_extracted_pos.bag ${LASER_DIR}/positive_4_extracted_pos.bag)
set_tests_properties(semnav_eval_train_legs PROPERTIES SKIP_RETURN_CODE 77)

# Person tracking on the shared following recording (Leigh et al. 2015's benchmark), scored with
# CLEAR-MOT; exit 77 = skipped when the data is absent. Checked: MOTA, MOTP, time per scan, and
# the followed person's tracked fraction and identity switches held at their measured figures;
# the followed-person targets (>= 95 %, <= 2 switches) are reported as targets in tracking.json
# while open (docs/experiments.md, "tracking"). The scorer is unit-tested by
# semnav_eval_clear_mot_test.
set(FOLLOW_BAG ${LASER_DIR}/person_following_outdoor_1)
add_test(NAME semnav_eval_tracking
  COMMAND sh -c "test -f '${FOLLOW_BAG}.bag' || exit 77; exec \"$0\" tracking --bag '${FOLLOW_BAG}.bag' --labels '${FOLLOW_BAG}.gt.csv' --out '${EVAL_OUT}/eval-tracking'"
          $<TARGET_FILE:semnav-eval>)
set_tests_properties(semnav_eval_legs semnav_eval_tracking PROPERTIES SKIP_RETURN_CODE 77)

# Plane extraction on the shared PCL clouds; exit 77 = skipped when the data is absent.
set(PCD_DIR ${SHARED_DATA}/pcd)
add_test(NAME semnav_eval_planes_sac
  COMMAND sh -c "test -d '${PCD_DIR}' || exit 77; exec \"$0\" planes '${PCD_DIR}/sac_plane_test.pcd' --quick --out '${EVAL_OUT}/eval-planes-sac'"
          $<TARGET_FILE:semnav-eval>)
add_test(NAME semnav_eval_planes_organized
  COMMAND sh -c "test -d '${PCD_DIR}' || exit 77; cd '${PCD_DIR}' && exec \"$0\" planes table_scene_mug_stereo_textured.pcd milk_cartoon_all_small_clorox.pcd frame_20121214T142255.814212.pcd frame_20121214T142256.068683.pcd frame_20121214T142256.332395.pcd --quick --out '${EVAL_OUT}/eval-planes'"
          $<TARGET_FILE:semnav-eval>)
# Grid A* against the Moving AI benchmark's optimal lengths; 77 = data absent.
set(MOVINGAI_DIR ${SHARED_DATA}/movingai)
add_test(NAME semnav_eval_movingai
  COMMAND sh -c "test -d '${MOVINGAI_DIR}' || exit 77; cd '${MOVINGAI_DIR}' && exec \"$0\" movingai arena.map arena.map.scen random-32-32-20.map random-32-32-20-random-1.scen --out '${EVAL_OUT}/eval-movingai'"
          $<TARGET_FILE:semnav-eval>)
set_tests_properties(semnav_eval_planes_sac semnav_eval_planes_organized semnav_eval_movingai
  PROPERTIES SKIP_RETURN_CODE 77)

# Pointing, Fig. 10: the object separation test. One user as in the paper (intended can lower,
# intended D_mah < 2), and users drawn from Table 2's population against the predicted fractions
# of ambiguous and correctly resolved gestures per separation (docs/experiments.md, "Pointing");
# ~15 s of CPU.
add_test(NAME semnav_eval_pointing
  COMMAND semnav-eval pointing --quick --out ${EVAL_OUT}/eval-pointing)
set_tests_properties(semnav_eval_pointing PROPERTIES TIMEOUT 300)
# The shipped pointing statistics are reproducible byte for byte from a full training run.
add_test(NAME semnav_eval_train_pointing
  COMMAND semnav-eval train-pointing --out ${EVAL_OUT}/eval-train-pointing)
# The simulated users point as accurately as the paper's (Table 2's sigma and mu at target_2).
add_test(NAME semnav_eval_pointing_population
  COMMAND semnav-eval pointing-population --quick --out ${EVAL_OUT}/eval-pointing-population)

# The shipped config/sign_detector.yml is reproducible byte for byte: the full train-signs run
# (seed 1) must write it exactly and pass its held-out checks (~7 min of CPU, 9 min of wall time
# at a load average of ~5). The longest tests: COST starts them first, beside the others.
add_test(NAME semnav_eval_train_signs
  COMMAND semnav-eval train-signs --out ${EVAL_OUT}/eval-train-signs)
set_tests_properties(semnav_eval_train_signs PROPERTIES TIMEOUT 3600 COST 1000)
# Door signs (paper 3.2): detector, OCR and an office tour mapping every sign.
add_test(NAME semnav_eval_signs COMMAND semnav-eval signs --quick --out ${EVAL_OUT}/eval-signs)
set_tests_properties(semnav_eval_signs PROPERTIES TIMEOUT 900 COST 500)
# Context-aware following (paper 6.2): labeling stop and door passing, behaviours on and off on
# two seeds, compared on named measures (docs/experiments.md, "context").
add_test(NAME semnav_eval_context COMMAND semnav-eval context --quick --out ${EVAL_OUT}/eval-context)
set_tests_properties(semnav_eval_context PROPERTIES TIMEOUT 300)
