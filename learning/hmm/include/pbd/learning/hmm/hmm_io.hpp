#pragma once

// Versioned save and load of trained HMM sets as JSON: {"format": "pbd.hmm",
// "version": 1, "emission": "discrete" | "diag_gmm", "models": [{"name",
// "initial", "a", "exit", ...emission parameters}]}. A file of another
// format or version is refused with a typed error, never half-read.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pbd/api/error.hpp"
#include "pbd/learning/hmm/training.hpp"

namespace pbd::learning {

/// The file format version this build writes and reads.
inline constexpr int kHmmFormatVersion = 1;

/// A model file is unreadable, of another format or version, or holds
/// inconsistent parameters. field() names what is wrong ("version",
/// "models[2].a", ...).
class ModelFormatError : public api::InputError {
 public:
  using api::InputError::InputError;
};

/// A named model, e.g. the primitive "cls".
template <class E>
struct NamedHmm {
  std::string name;
  Hmm<E> model;
};

/// Writes `models` to `path` atomically (a temporary file renamed over the
/// target, so a failed write leaves any old file intact). Throws
/// std::runtime_error if the file cannot be written.
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiscreteEmission>>& models);
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiagGmmEmission>>& models);

/// As above, with `extra`'s members (an object) added at the top level of
/// the file, e.g. the "network" of a trained spotter (spotter.hpp) or the
/// posture clusters of a grasp recogniser (grasp.hpp).
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiagGmmEmission>>& models, const nlohmann::json& extra);
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiscreteEmission>>& models,
                 const nlohmann::json& extra);

/// Reads a model set written by save_models. Throws ModelFormatError.
/// With `extra`, the file's top-level members other than the models' own
/// (format, version, emission, models) are copied there (an empty object
/// when there are none).
std::vector<NamedHmm<DiscreteEmission>> load_discrete_models(const std::filesystem::path& path,
                                                             nlohmann::json* extra = nullptr);
std::vector<NamedHmm<DiagGmmEmission>> load_gmm_models(const std::filesystem::path& path,
                                                       nlohmann::json* extra = nullptr);

}  // namespace pbd::learning
