# The store reads its own file back through SQLite to check what it wrote (hashes, triggers).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3_TEST REQUIRED IMPORTED_TARGET sqlite3)
ankle_unit_test(test_store
  SOURCES store_test.cpp store_accounts_test.cpp store_sides_test.cpp store_outbox_test.cpp store_clinic_test.cpp
    store_session_notes_test.cpp
    store_clinic_import_test.cpp
    accounts_test.cpp
  DEPS ankle_store PkgConfig::SQLITE3_TEST nlohmann_json::nlohmann_json
  LABELS unit)
