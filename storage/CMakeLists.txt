# semnav_storage: persistence in SQLite. Allowed dependencies: semnav_core, SQLite3.
find_package(SQLite3 REQUIRED)

add_library(semnav_storage
  src/database.cpp
  src/migrations.cpp
  src/sqlite_util.cpp
)
target_include_directories(semnav_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(semnav_storage PUBLIC semnav_core PRIVATE SQLite::SQLite3)
target_compile_definitions(semnav_storage PRIVATE SEMNAV_VERSION="${PROJECT_VERSION}")

semnav_add_test(semnav_storage_test
  SOURCES src/database_test.cpp
  LIBS semnav_storage SQLite::SQLite3)
if(TARGET semnav_storage_test)
  # The test drives the internal migration runner with deliberately broken scripts.
  target_include_directories(semnav_storage_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()
