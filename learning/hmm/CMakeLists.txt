# pbd::learning::hmm — HMM algorithms (forward, backward, Viterbi), discrete and
# diagonal-GMM emissions, embedded Baum-Welch, versioned model files, k-means.
pbd_library(learning_hmm
  SOURCES src/hmm.cpp src/emissions.cpp src/training.cpp src/hmm_io.cpp src/kmeans.cpp
  DEPS pbd::api Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
