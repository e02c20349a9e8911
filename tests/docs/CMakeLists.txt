# The docs lint (lint.py; rules in docs/README.md): README.md and docs/*.md links, images and
# anchors resolve, and every command block is run by a test of this build or marked an example.
# docs_lint_selftest runs the lint on fixtures/ (a good page and a page with one problem of each
# kind, broken links among them) and checks that it reports each one and exits 1.
find_program(SEMNAV_DOCS_PYTHON NAMES python3 HINTS /usr/bin)
if(SEMNAV_DOCS_PYTHON)
  add_test(NAME docs_lint
    COMMAND ${SEMNAV_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/lint.py
      --root ${PROJECT_SOURCE_DIR} --build-dir ${PROJECT_BINARY_DIR} --ctest ${CMAKE_CTEST_COMMAND})
  set_tests_properties(docs_lint PROPERTIES
    TIMEOUT 120
    PASS_REGULAR_EXPRESSION "docs_lint: [1-9][0-9]* files, 0 problems")
  add_test(NAME docs_lint_selftest
    COMMAND ${SEMNAV_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/lint.py
      --selftest ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
  set_tests_properties(docs_lint_selftest PROPERTIES
    TIMEOUT 60
    PASS_REGULAR_EXPRESSION "docs_lint selftest: [1-9][0-9]* passed, 0 failed")
else()
  message(STATUS "python3 not found: docs_lint disabled")
endif()
