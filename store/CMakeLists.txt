# pbd::store — the model store: versioned task models in SQLite or PostgreSQL.
pbd_library(store
  SOURCES src/model_store_common.cpp src/model_store_sqlite.cpp src/model_store_postgres.cpp
  DEPS pbd::api
  PRIVATE_DEPS nlohmann_json::nlohmann_json SQLite::SQLite3 PkgConfig::PQXX PkgConfig::PQ)
