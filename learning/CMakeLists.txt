# pbd::learning — HMM library (this folder so far: core algorithms, discrete
# and diagonal-GMM emissions, embedded Baum-Welch, versioned model files);
# gesture spotting, grasp recognition, task models and the model store follow.
pbd_library(learning
  SOURCES src/hmm.cpp src/emissions.cpp src/training.cpp src/hmm_io.cpp src/kmeans.cpp src/grasp.cpp src/glove_features.cpp src/spotter.cpp src/spotter_training.cpp
    src/model_store_common.cpp src/model_store_sqlite.cpp src/model_store_postgres.cpp
    src/rough_model.cpp src/session.cpp src/abstraction.cpp src/merge.cpp
    src/polyhedron.cpp src/contact.cpp src/dof.cpp src/behaviour.cpp
  DEPS pbd::api Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS nlohmann_json::nlohmann_json SQLite::SQLite3 PkgConfig::PQXX PkgConfig::PQ)
