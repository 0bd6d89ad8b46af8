#include "pbd/learning/hmm/hmm_io.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pbd/api/json_reader.hpp"

namespace pbd::learning {

namespace {

using api::JsonReader;
using nlohmann::json;

json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

json mat(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vec(m.row(i).transpose()));
  return rows;
}

Eigen::VectorXd read_vec(const JsonReader& in) {
  const std::vector<double> v = in.numbers();
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Eigen::MatrixXd read_mat(const JsonReader& in) {
  const auto rows = in.non_empty_array();
  const Eigen::VectorXd first = read_vec(rows[0]);
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), first.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Eigen::VectorXd row = read_vec(rows[i]);
    if (row.size() != first.size())
      rows[i].fail("all rows must have " + std::to_string(first.size()) + " entries");
    m.row(static_cast<Eigen::Index>(i)) = row.transpose();
  }
  return m;
}

// Runs `make`, whose InputError (a model's own check: Transitions::validate,
// an emission's constructor) names a field relative to `where`.
template <class Make>
auto checked(const std::string& where, Make&& make) {
  try {
    return make();
  } catch (const api::InputError& e) {
    throw e.prefixed(where);
  }
}

json transitions_json(const Transitions& t) {
  return {{"initial", vec(t.initial)}, {"a", mat(t.a)}, {"exit", vec(t.exit)}};
}

Transitions read_transitions(const JsonReader& in) {
  Transitions t;
  t.initial = read_vec(in.at("initial"));
  t.a = read_mat(in.at("a"));
  t.exit = read_vec(in.at("exit"));
  checked(in.path(), [&] { t.validate(); });
  return t;
}

json emission_json(const DiscreteEmission& e) { return {{"prob", mat(e.prob())}}; }

json emission_json(const DiagGmmEmission& e) {
  json states = json::array();
  for (int j = 0; j < e.states(); ++j) {
    json comps = json::array();
    const Eigen::VectorXd w = e.weights(j);
    for (int m = 0; m < e.components(); ++m) {
      comps.push_back(
          {{"weight", w(m)}, {"mean", vec(e.mean(j, m))}, {"variance", vec(e.variance(j, m))}});
    }
    states.push_back(comps);
  }
  return {{"dims", e.dims()},
          {"components", e.components()},
          {"variance_floor", vec(e.variance_floor())},
          {"states", states}};
}

DiscreteEmission read_emission(const JsonReader& in, const DiscreteEmission*) {
  const Eigen::MatrixXd prob = read_mat(in.at("prob"));
  return checked(in.path(), [&] { return DiscreteEmission(prob); });
}

DiagGmmEmission read_emission(const JsonReader& in, const DiagGmmEmission*) {
  const auto states = in.at("states").array();
  const int dims = in.at("dims").integer();
  const int comps = in.at("components").integer();
  DiagGmmEmission e = checked(
      in.path(), [&] { return DiagGmmEmission(static_cast<int>(states.size()), comps, dims); });
  for (std::size_t s = 0; s < states.size(); ++s) {
    const auto components = states[s].array();
    if (components.size() != static_cast<std::size_t>(comps))
      states[s].fail("expected one entry per component");
    for (std::size_t m = 0; m < components.size(); ++m) {
      const JsonReader& c = components[m];
      const double weight = c.at("weight").number();
      const Eigen::VectorXd mean = read_vec(c.at("mean"));
      const Eigen::VectorXd variance = read_vec(c.at("variance"));
      checked(in.path(), [&] {
        e.set_component(static_cast<int>(s), static_cast<int>(m), weight, mean, variance);
      });
    }
  }
  const Eigen::VectorXd floor = read_vec(in.at("variance_floor"));
  checked(in.path(), [&] { e.set_variance_floor(floor); });
  return e;
}

template <class E>
void save(const std::filesystem::path& path, const std::vector<NamedHmm<E>>& models,
          const char* kind, const json& extra = json::object()) {
  json out = extra;
  out["format"] = "pbd.hmm";
  out["version"] = kHmmFormatVersion;
  out["emission"] = kind;
  json list = json::array();
  for (const auto& m : models) {
    json entry = transitions_json(m.model.transitions);
    entry["name"] = m.name;
    entry["emission"] = emission_json(m.model.emission);
    list.push_back(entry);
  }
  out["models"] = list;
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << out.dump(1) << "\n";
    if (!f) throw std::runtime_error("cannot write model file " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

template <class E>
std::vector<NamedHmm<E>> read_models(const JsonReader& in, const char* kind) {
  const JsonReader format = in.object().at("format");
  if (format.string() != "pbd.hmm") format.fail("expected \"pbd.hmm\"");
  const JsonReader version = in.at("version");
  if (version.integer() != kHmmFormatVersion)
    version.fail("this build reads version " + std::to_string(kHmmFormatVersion));
  const JsonReader emission = in.at("emission");
  if (emission.string() != kind) emission.fail(std::string("expected \"") + kind + "\"");
  std::vector<NamedHmm<E>> out;
  for (const auto& m : in.at("models").array()) {
    std::string name = m.at("name").string();
    Transitions t = read_transitions(m);
    const JsonReader e_in = m.at("emission");
    E e = read_emission(e_in, static_cast<const E*>(nullptr));
    if (e.states() != t.size()) {
      throw api::InputError(e_in.field(), std::to_string(e.states()) + " states",
                            "must match the " + std::to_string(t.size()) + " of the transitions");
    }
    out.push_back({std::move(name), Hmm<E>{std::move(t), std::move(e)}});
  }
  return out;
}

template <class E>
std::vector<NamedHmm<E>> load(const std::filesystem::path& path, const char* kind,
                              json* extra = nullptr) {
  std::ifstream f(path);
  if (!f) throw ModelFormatError("path", path.string(), "cannot open the model file");
  const json j = json::parse(f, nullptr, false);
  if (j.is_discarded()) throw ModelFormatError("path", path.string(), "not valid JSON");
  std::vector<NamedHmm<E>> out;
  try {
    out = read_models<E>(JsonReader(j), kind);
  } catch (const api::InputError& e) {
    throw ModelFormatError(e.field(), e.value(), e.reason());
  }
  if (extra != nullptr) {
    *extra = json::object();
    for (const auto& [k, v] : j.items()) {
      if (k != "format" && k != "version" && k != "emission" && k != "models") (*extra)[k] = v;
    }
  }
  return out;
}

}  // namespace

void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiscreteEmission>>& models) {
  save(path, models, "discrete");
}
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiagGmmEmission>>& models) {
  save(path, models, "diag_gmm");
}
std::vector<NamedHmm<DiscreteEmission>> load_discrete_models(const std::filesystem::path& path,
                                                             json* extra) {
  return load<DiscreteEmission>(path, "discrete", extra);
}
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiagGmmEmission>>& models, const json& extra) {
  if (!extra.is_object()) throw std::invalid_argument("save_models: extra must be a JSON object");
  save(path, models, "diag_gmm", extra);
}
void save_models(const std::filesystem::path& path,
                 const std::vector<NamedHmm<DiscreteEmission>>& models, const json& extra) {
  if (!extra.is_object()) throw std::invalid_argument("save_models: extra must be a JSON object");
  save(path, models, "discrete", extra);
}
std::vector<NamedHmm<DiagGmmEmission>> load_gmm_models(const std::filesystem::path& path,
                                                       json* extra) {
  return load<DiagGmmEmission>(path, "diag_gmm", extra);
}

}  // namespace pbd::learning
