# ankle_store: SQLite persistence (WAL, migrations) and password/token hashing (libsodium).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
ankle_library(ankle_store
  SOURCES src/store.cpp src/store_schema.cpp src/store_accounts.cpp src/store_audit.cpp
    src/store_records.cpp src/store_limits.cpp src/store_idempotency.cpp src/store_outbox.cpp src/store_goals.cpp src/store_telemetry.cpp
    src/store_library.cpp src/store_clinic.cpp
    src/store_clinic_import.cpp src/store_clinic_same.cpp
    src/store_clinic_history.cpp src/store_session_notes.cpp
  PUBLIC_DEPS ankle_records ankle_recording
  PRIVATE_DEPS ankle_json PkgConfig::SQLITE3 PkgConfig::SODIUM)
