# semnav_core: pure algorithms. Allowed dependencies: Eigen, Ceres, PCL, OpenCV, Tesseract (local
# OCR of door signs, no network). No sockets, SQL, JSON, threads or wall clock.
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d ml objdetect)
find_package(PCL REQUIRED COMPONENTS common features segmentation surface)

add_library(semnav_core
  src/types.cpp
  src/scan_points.cpp
  src/motion/unicycle.cpp
  src/control/command_gate.cpp
  src/control/collision_check.cpp
  src/control/dwa.cpp
  src/nav/landmark_goal.cpp
  src/tasks/task.cpp
  src/slam/models.cpp
  src/slam/factors.cpp
  src/slam/jcbb.cpp
  src/slam/semantic_slam.cpp
  src/slam/shared_map.cpp
  src/slam/landmark_frame.cpp
  src/localization/scan_agreement.cpp
  src/people/tracker.cpp
  src/follow/follower.cpp
  src/follow/follow_task.cpp
  src/follow/context_behaviors.cpp
  src/mapping/hull.cpp
  src/mapping/plane_fit.cpp
  src/mapping/plane_extraction.cpp
  src/mapping/cell_planes.cpp
  src/mapping/line_extraction.cpp
  src/people/laser_features.cpp
  src/people/laser_detectors.cpp
  src/people/leg_forest.cpp
  src/nav/grid_astar.cpp
  src/nav/movingai.cpp
  src/nav/social_costs.cpp
  src/nav/social_force.cpp
  src/nav/human_aware_planner.cpp
  src/semantic_map/label.cpp
  src/semantic_map/object_model.cpp
  src/nav/go_to_task.cpp
)
target_include_directories(semnav_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(semnav_core PUBLIC Eigen3::Eigen)
# PCL, Ceres and OpenCV stay private to the translation units that use them (build hygiene).
target_link_libraries(semnav_core PRIVATE Ceres::ceres ${OpenCV_LIBS} ${PCL_LIBRARIES})
target_include_directories(semnav_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})

# Core types, scan points, unicycle model, command gate, collision check, tasks, map labels.
semnav_add_test(semnav_core_test
  SOURCES
    src/types_test.cpp
    src/scan_points_test.cpp
    src/motion/unicycle_test.cpp
    src/control/command_gate_test.cpp
    src/control/collision_check_test.cpp
    src/tasks/task_test.cpp
    src/semantic_map/label_test.cpp
    src/semantic_map/object_model_test.cpp
  LIBS semnav_core)

# Laser people detection: segment features, the trained detectors and the leg forest.
semnav_add_test(semnav_people_detect_test
  SOURCES
    src/people/laser_features_test.cpp
    src/people/laser_detectors_test.cpp
    src/people/leg_forest_test.cpp
  LIBS semnav_core)

# Mapping front end: plane hulls, plane extraction from RGB-D and line extraction from scans.
semnav_add_test(semnav_mapping_frontend_test
  SOURCES
    src/mapping/hull_test.cpp
    src/mapping/plane_extraction_test.cpp
    src/mapping/line_extraction_test.cpp
  LIBS semnav_core)

# NaN / inf / empty scans and clouds through perception: no crash, no non-finite output.
semnav_add_test(semnav_hostile_sensor_test SOURCES src/people/hostile_sensor_test.cpp LIBS semnav_core)
# It runs the shipped detector models (config/people_detectors.txt).
if(TARGET semnav_hostile_sensor_test)
  target_compile_definitions(semnav_hostile_sensor_test PRIVATE
    SEMNAV_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()

# Static grid planner (A*), incl. the Moving AI benchmark ground truth (../shared/data/movingai).
semnav_add_test(semnav_nav_test SOURCES src/nav/grid_astar_test.cpp LIBS semnav_core)
# Human-aware planner (paper 6.1.2): social costs, Social Force Model, static + dynamic planner.
semnav_add_test(semnav_human_aware_test
  SOURCES
    src/nav/social_costs_test.cpp
    src/nav/social_force_test.cpp
    src/nav/human_aware_planner_test.cpp
  LIBS semnav_core)

# People tracker, person follower, follow task and its context behaviours (paper 6.2).
semnav_add_test(semnav_follow_test
  SOURCES
    src/people/tracker_test.cpp
    src/follow/follower_test.cpp
    src/follow/follow_task_test.cpp
    src/follow/context_behaviors_test.cpp
  LIBS semnav_core)

# Semantic SLAM back end (factor graph, JCBB); Ceres for the numeric Jacobian checks.
semnav_add_test(semnav_slam_test
  SOURCES
    src/slam/models_test.cpp
    src/slam/jcbb_test.cpp
    src/slam/semantic_slam_test.cpp
    src/slam/shared_map_test.cpp
  LIBS semnav_core Ceres::ceres)

# DWA local planner (paper 6.1.2) and the metric goal from semantic-map landmarks (6.1.1).
# The scan's agreement with the occupancy map (a shared building frame) and landmarks moved
# between frames.
semnav_add_test(semnav_frame_test
  SOURCES
    src/localization/scan_agreement_test.cpp
    src/slam/landmark_frame_test.cpp
  LIBS semnav_core)
semnav_add_test(semnav_dwa_test SOURCES src/control/dwa_test.cpp LIBS semnav_core)
semnav_add_test(semnav_landmark_goal_test SOURCES src/nav/landmark_goal_test.cpp LIBS semnav_core)

# Pointing gestures (paper 4.2; Table 2 statistics ship in config/pointing_stats.txt) and plane
# targets for labeling (4.3).
target_sources(semnav_core PRIVATE src/gesture/pointing.cpp src/labeling/plane_target.cpp)
semnav_add_test(semnav_gesture_test
  SOURCES
    src/gesture/pointing_test.cpp
    src/labeling/plane_target_test.cpp
  LIBS semnav_core)

# The go_to task (paper 6.1): landmark goal -> human-aware plan -> DWA, replanning when blocked.
semnav_add_test(semnav_go_to_test SOURCES src/nav/go_to_task_test.cpp LIBS semnav_core)

# Door signs (paper 3.2): HOG + linear SVM detector (model in config/sign_detector.yml) and OCR.
target_sources(semnav_core PRIVATE src/signs/gray_image.cpp src/signs/sign_detector.cpp
  src/signs/sign_text.cpp src/signs/sign_reader.cpp src/signs/sign_observer.cpp)
# OCR: Tesseract (Debian libtesseract-dev + tesseract-ocr-eng), used by sign_reader.cpp only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TESSERACT REQUIRED IMPORTED_TARGET tesseract lept)
target_link_libraries(semnav_core PRIVATE PkgConfig::TESSERACT)
# Door sign detection, reading and observation; the reader test draws its plates with OpenCV.
semnav_add_test(semnav_signs_test
  SOURCES src/signs/sign_detector_test.cpp src/signs/sign_reader_test.cpp
    src/signs/sign_observer_test.cpp
  LIBS semnav_core ${OpenCV_LIBS})
if(TARGET semnav_signs_test)
  target_include_directories(semnav_signs_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

# Interactive labeling sessions (paper 4.3, Fig. 3) and the camera mast aimed at the user.
target_sources(semnav_core PRIVATE src/labeling/labeling_session.cpp src/labeling/camera_aim.cpp)
semnav_add_test(semnav_labeling_test
  SOURCES src/labeling/labeling_session_test.cpp src/labeling/camera_aim_test.cpp
  LIBS semnav_core)

# Object labeling (paper 4.3) on the lab table with two cans, rendered by semnav_sim.
target_sources(semnav_core PRIVATE src/labeling/object_segmentation.cpp)
semnav_add_test(semnav_object_labeling_test SOURCES src/labeling/object_segmentation_test.cpp
  LIBS semnav_core semnav_sim)
