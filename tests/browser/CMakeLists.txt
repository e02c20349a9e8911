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
    set_tests_properties(browser_viewer PROPERTIES TIMEOUT 180)
    # The Fig. 3 flow walks ~25 m of simulated office (about 60 s of sim time).
    # Disabled before for the follower (the user lost at door 214, the robot lagging at the
    # doorway). The last cause: the floor plane signalled a labeling stop at the user's first
    # stop, the robot fell 4.7 m behind and lost the user behind the door frame (4 of 4 runs).
    # With the floor excluded, newcomer tracks re-acquired and the user pointing again when no
    # gesture was taken: 6 of 7 runs before the re-pointing (the failure: the one gesture not
    # taken), 3 of 3 after it (one needed a second gesture), 35-45 s wall each. Then (loaded
    # runs, 1 in ~10): the robot stood pressed against door 214's frame post (the follower's grid
    # contact check and the gate's exact one disagreed; fixed, follower.h contact_margin), and a
    # gesture inside two overlapping hulls was not called ambiguous (fixed, gesture::Decide):
    # 12 of 12 runs after, 2 at a time.
    set_tests_properties(browser_fig3 PROPERTIES TIMEOUT 480)
    set_tests_properties(browser_phone_reconnect PROPERTIES TIMEOUT 180)
    # The phone at 412x900: the E-STOP bar on screen and working whatever is open and however far
    # the page scrolls, people's names on the map apart, the map tools off the map.
    set_tests_properties(browser_phone_layout PROPERTIES TIMEOUT 240)
    # Label Object at the lab table (paper 4.3).
    set_tests_properties(browser_objects PROPERTIES TIMEOUT 180)
    # The camera mast turns toward the user while a labeling session waits (the FOV wedge).
    set_tests_properties(browser_camera PROPERTIES TIMEOUT 120)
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
    # Label the table + Go to "Table" take ~36 s of sim time; on a 2-core machine loaded with
    # other builds the simulation ran at a measured 0.06-0.2 of real time (350 s wall), hence the
    # generous bound (a hang detector, not a speed assertion). The mapping lockstep
    # (--sim-mapping-lag 0.5, in the test) keeps the mapper's frames per sim second.
    # History: disabled after fresh-clone CIs failed to take the gesture; the user now points
    # again when no gesture was taken (up to 3). The last failures were the follower's: the
    # floor plane signalled a labeling stop at the user's first stop (the robot fell behind), and
    # the gate zeroed refused commands' rotation too (the robot stood by a wall). With both fixed:
    # table 6 of 6 runs, tour 6 of 6.
    set_tests_properties(browser_scenario_table PROPERTIES TIMEOUT 900)
    set_tests_properties(browser_scenario_door browser_scenario_tour PROPERTIES TIMEOUT 600)
    # Door passing (disabled until this session): the scenario sends the robot to face door
    # 211's plate (a go_to pose) so the sign is mapped, then follows again. Fixed on the way, each
    # measured in browser runs: the robot turned its back on the user holding the door on its way
    # to the goal 3 m into the room and lost their track (door passing now goes on unseen,
    # DoorPassingOptions::unseen_wait); it circled its approach goal 0.1-0.15 m away for 10 s
    # (DwaOptions::goal_turn_min_angle); its go_to stood "blocked" 0.56-0.59 m from the user for
    # 15 s without backing off (GoToTask::RearIsFree refused any point within the user's margin,
    # even away from them); the cue missed a gesture 46 deg off the door's normal (the user now
    # points straight into the room, and again if the robot did not take it). 5 of 5 runs after.
    # The viewer against a server that requires its API token (the token prompt, #token= links).
    add_test(NAME browser_token
      COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/token.test.mjs
        --server $<TARGET_FILE:semnav-server>
        --web-root ${PROJECT_SOURCE_DIR}/web_client)
    set_tests_properties(browser_token PROPERTIES
      TIMEOUT 180
      PASS_REGULAR_EXPRESSION "browser-token: [1-9][0-9]* passed, 0 failed")
  else()
    message(STATUS "node not found: browser tests disabled")
  endif()
endif()
