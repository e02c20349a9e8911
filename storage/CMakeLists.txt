# semnav_storage: persistence in SQLite (one robot) or PostgreSQL (a fleet sharing one map).
# Allowed dependencies: semnav_core, SQLite3, libpq.
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq (Debian: libpq-dev)

add_library(semnav_storage
  src/database.cpp
  src/landmark_codec.cpp
  src/map_store.cpp
  src/migrations.cpp
  src/outbox_store.cpp
  src/pg_database.cpp
  src/sqlite_util.cpp
)
target_include_directories(semnav_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(semnav_storage PUBLIC semnav_core PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL)
target_compile_definitions(semnav_storage PRIVATE SEMNAV_VERSION="${PROJECT_VERSION}")

if(SEMNAV_BUILD_TESTS)
  # A throw-away PostgreSQL server for tests (initdb + pg_ctl in a temporary folder).
  add_library(semnav_pg_test_server STATIC testing/pg_test_server.cpp)
  target_include_directories(semnav_pg_test_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/testing)
  target_link_libraries(semnav_pg_test_server PUBLIC semnav_core PRIVATE PostgreSQL::PostgreSQL)
  # The same server for tests that are not C++ (the browser tests spawn it; it stops when their
  # pipe to its stdin closes).
  add_executable(semnav-pg-test-server testing/pg_test_server_main.cpp)
  target_link_libraries(semnav-pg-test-server PRIVATE semnav_pg_test_server)
endif()

semnav_add_test(semnav_storage_test
  SOURCES src/database_test.cpp src/map_store_test.cpp src/outbox_store_test.cpp
  LIBS semnav_storage semnav_pg_test_server SQLite::SQLite3 PostgreSQL::PostgreSQL)
if(TARGET semnav_storage_test)
  # The test drives the internal migration runner with deliberately broken scripts.
  target_include_directories(semnav_storage_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()
