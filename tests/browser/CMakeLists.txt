# Browser tests of the web client against a real semnav-server (needs `npm ci --prefix tests/browser`
# and Debian chromium at /usr/bin/chromium). Each test spawns its own server; they share a lock so
# two simulated offices never compete for the CPU. Screenshots go to build/test-artifacts.
if(TARGET semnav-server)
  find_program(NODE_EXECUTABLE node)
  if(NODE_EXECUTABLE)
    foreach(t viewer fig3 phone_reconnect phone_layout objects camera)
      add_test(NAME browser_${t}
        COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${t}.test.mjs
          --server $<TARGET_FILE:semnav-server>
          --artifacts ${PROJECT_BINARY_DIR}/test-artifacts
          --web-root ${PROJECT_SOURCE_DIR}/web_client)
      set_tests_properties(browser_${t} PROPERTIES
        RESOURCE_LOCK semnav_browser
        PASS_REGULAR_EXPRESSION "browser: [1-9][0-9]* passed, 0 failed")
    endforeach()
    # The tests wait on simulated progress in sim time (harness.mjs waitSim); their wall-clock net
    # only catches a hung server (HANG_MS: 2 min without sim time passing). A loaded 2-core
    # machine runs the simulation at 0.06-0.2x real time ("Label the table" took 16 s of wall time
    # per second of sim time there), so each TIMEOUT is about twenty times the test's sim time at
    # real time (each run prints it last: "server: N s of sim time in M s of wall time") and more
    # than the net.
    # The viewer: ~90 s of sim time.
    set_tests_properties(browser_viewer PROPERTIES TIMEOUT 1800)
    # The Fig. 3 flow: follow, label the table by pointing, go to "Table" (~80 s of sim time).
    set_tests_properties(browser_fig3 PROPERTIES TIMEOUT 1600)
    # ~50 s of sim time over the two server runs.
    set_tests_properties(browser_phone_reconnect PROPERTIES TIMEOUT 1000)
    # The phone at 412x900: the E-STOP bar on screen and working whatever is open and however far
    # the page scrolls, people's names on the map apart, the map tools off the map (~30 s of sim
    # time).
    set_tests_properties(browser_phone_layout PROPERTIES TIMEOUT 600)
    # Label Object at the lab table (paper 4.3; ~50 s of sim time).
    set_tests_properties(browser_objects PROPERTIES TIMEOUT 1000)
    # The camera mast turns toward the user while a labeling session waits (the FOV wedge; ~20 s
    # of sim time).
    set_tests_properties(browser_camera PROPERTIES TIMEOUT 450)
    # The scenario buttons, each on a fresh server with the simulation sped up (sim seconds per
    # wall second): Label the table + Go to "Table", Door passing, Map the corridor.
    foreach(s table door tour)
      add_test(NAME browser_scenario_${s}
        COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scenarios.test.mjs
          --server $<TARGET_FILE:semnav-server>
          --scenario ${s} --realtime-factor 2
          --artifacts ${PROJECT_BINARY_DIR}/test-artifacts
          --web-root ${PROJECT_SOURCE_DIR}/web_client)
      set_tests_properties(browser_scenario_${s} PROPERTIES
        RESOURCE_LOCK semnav_browser
        PASS_REGULAR_EXPRESSION "browser: [1-9][0-9]* passed, 0 failed")
    endforeach()
    # Generous bounds are hang detectors, not speed assertions: on a loaded 2-core machine the
    # simulation may run far slower than asked (measured 0.07-0.27 with 2 asked); the mapping
    # lockstep (--sim-mapping-lag 0.5, in the test) keeps the mapper's frames per sim second. The
    # scenarios wait in sim time, the test's wall-clock net only catches a hung server, and the
    # TIMEOUTs are twenty times the sim time (as above): table ~50 s, door and tour ~35 s each.
    set_tests_properties(browser_scenario_table PROPERTIES TIMEOUT 1000)
    set_tests_properties(browser_scenario_door browser_scenario_tour PROPERTIES TIMEOUT 800)
    # Two robots on one PostgreSQL database (a throw-away server): a landmark named in robot A's
    # viewer appears named on robot B's map (~40 s of sim time at real time; skipped without
    # PostgreSQL's server programs).
    if(TARGET semnav-pg-test-server)
      add_test(NAME browser_fleet
        COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/fleet.test.mjs
          --server $<TARGET_FILE:semnav-server>
          --pg-server $<TARGET_FILE:semnav-pg-test-server>
          --artifacts ${PROJECT_BINARY_DIR}/test-artifacts
          --web-root ${PROJECT_SOURCE_DIR}/web_client)
      set_tests_properties(browser_fleet PROPERTIES
        RESOURCE_LOCK semnav_browser
        TIMEOUT 900
        SKIP_RETURN_CODE 77
        PASS_REGULAR_EXPRESSION "browser: [1-9][0-9]* passed, 0 failed")
    endif()
    # The viewer against a server that requires its API token (the token prompt, #token= links).
    add_test(NAME browser_token
      COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/token.test.mjs
        --server $<TARGET_FILE:semnav-server>
        --web-root ${PROJECT_SOURCE_DIR}/web_client)
    set_tests_properties(browser_token PROPERTIES
      TIMEOUT 180
      PASS_REGULAR_EXPRESSION "browser-token: [1-9][0-9]* passed, 0 failed")
    # The viewer on a replayed real recording (--robot replay): a moving robot following a person.
    set(REPLAY_BAG ${PROJECT_SOURCE_DIR}/../shared/data/laser/person_following_outdoor_1)
    add_test(NAME browser_replay
      COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/replay.test.mjs
        --server $<TARGET_FILE:semnav-server>
        --bag ${REPLAY_BAG}.bag --labels ${REPLAY_BAG}.gt.csv
        --ros-config ${PROJECT_SOURCE_DIR}/config/ros_replay_leg_tracker_outdoor.yaml
        --artifacts ${PROJECT_BINARY_DIR}/test-artifacts
        --web-root ${PROJECT_SOURCE_DIR}/web_client)
    set_tests_properties(browser_replay PROPERTIES
      RESOURCE_LOCK semnav_browser
      TIMEOUT 1200
      SKIP_RETURN_CODE 77
      PASS_REGULAR_EXPRESSION "browser: [1-9][0-9]* passed, 0 failed")
  else()
    message(STATUS "node not found: browser tests disabled")
  endif()
endif()
