#include "pbd/learning/hmm/hmm_io.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace pbd::learning {

namespace {

using nlohmann::json;

json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

json mat(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vec(m.row(i).transpose()));
  return rows;
}

Eigen::VectorXd read_vec(const json& j, const std::string& field) {
  if (!j.is_array())
    throw ModelFormatError(field, j.dump().substr(0, 40), "expected an array of numbers");
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number())
      throw ModelFormatError(field + "[" + std::to_string(i) + "]", j[i].dump(),
                             "expected a number");
    v(static_cast<Eigen::Index>(i)) = j[i].get<double>();
  }
  return v;
}

Eigen::MatrixXd read_mat(const json& j, const std::string& field) {
  if (!j.is_array() || j.empty())
    throw ModelFormatError(field, j.dump().substr(0, 40), "expected an array of rows");
  const Eigen::VectorXd first = read_vec(j[0], field + "[0]");
  Eigen::MatrixXd m(static_cast<Eigen::Index>(j.size()), first.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const Eigen::VectorXd row = read_vec(j[i], field + "[" + std::to_string(i) + "]");
    if (row.size() != first.size()) {
      throw ModelFormatError(field + "[" + std::to_string(i) + "]",
                             std::to_string(row.size()) + " entries",
                             "all rows must have " + std::to_string(first.size()));
    }
    m.row(static_cast<Eigen::Index>(i)) = row.transpose();
  }
  return m;
}

const json& member(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw ModelFormatError(where + "." + key, "missing", "required");
  return j.at(key);
}

json transitions_json(const Transitions& t) {
  return {{"initial", vec(t.initial)}, {"a", mat(t.a)}, {"exit", vec(t.exit)}};
}

Transitions read_transitions(const json& j, const std::string& where) {
  Transitions t;
  t.initial = read_vec(member(j, "initial", where), where + ".initial");
  t.a = read_mat(member(j, "a", where), where + ".a");
  t.exit = read_vec(member(j, "exit", where), where + ".exit");
  try {
    t.validate();
  } catch (const api::InputError& e) {
    throw ModelFormatError(where + "." + e.field(), e.value(), e.what());
  }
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

DiscreteEmission read_emission(const json& j, const std::string& where, const DiscreteEmission*) {
  try {
    return DiscreteEmission(read_mat(member(j, "prob", where), where + ".prob"));
  } catch (const ModelFormatError&) {
    throw;
  } catch (const api::InputError& e) {
    throw ModelFormatError(where + "." + e.field(), e.value(), e.what());
  }
}

DiagGmmEmission read_emission(const json& j, const std::string& where, const DiagGmmEmission*) {
  const json& states = member(j, "states", where);
  const json& dims = member(j, "dims", where);
  const json& comps = member(j, "components", where);
  if (!states.is_array() || !dims.is_number_integer() || !comps.is_number_integer()) {
    throw ModelFormatError(where, "states/dims/components", "expected an array and two integers");
  }
  try {
    DiagGmmEmission e(static_cast<int>(states.size()), comps.get<int>(), dims.get<int>());
    for (std::size_t s = 0; s < states.size(); ++s) {
      const std::string sw = where + ".states[" + std::to_string(s) + "]";
      if (!states[s].is_array() || states[s].size() != comps.get<std::size_t>()) {
        throw ModelFormatError(sw, states[s].dump().substr(0, 40),
                               "expected one entry per component");
      }
      for (std::size_t m = 0; m < states[s].size(); ++m) {
        const std::string cw = sw + "[" + std::to_string(m) + "]";
        const json& c = states[s][m];
        e.set_component(static_cast<int>(s), static_cast<int>(m),
                        member(c, "weight", cw).get<double>(),
                        read_vec(member(c, "mean", cw), cw + ".mean"),
                        read_vec(member(c, "variance", cw), cw + ".variance"));
      }
    }
    e.set_variance_floor(read_vec(member(j, "variance_floor", where), where + ".variance_floor"));
    return e;
  } catch (const ModelFormatError&) {
    throw;
  } catch (const api::InputError& e) {
    throw ModelFormatError(where + "." + e.field(), e.value(), e.what());
  } catch (const json::exception& e) {
    throw ModelFormatError(where, "bad value", e.what());
  }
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
std::vector<NamedHmm<E>> load(const std::filesystem::path& path, const char* kind,
                              json* extra = nullptr) {
  std::ifstream f(path);
  if (!f) throw ModelFormatError("path", path.string(), "cannot open the model file");
  const json j = json::parse(f, nullptr, false);
  if (j.is_discarded()) throw ModelFormatError("path", path.string(), "not valid JSON");
  if (!j.is_object() || j.value("format", "") != "pbd.hmm") {
    throw ModelFormatError("format",
                           j.is_object() ? j.value("format", "(missing)") : "(not an object)",
                           "expected \"pbd.hmm\"");
  }
  const json& version = member(j, "version", "file");
  if (!version.is_number_integer() || version.get<int>() != kHmmFormatVersion) {
    throw ModelFormatError("version", version.dump(),
                           "this build reads version " + std::to_string(kHmmFormatVersion));
  }
  if (j.value("emission", "") != kind) {
    throw ModelFormatError("emission", j.value("emission", "(missing)"),
                           std::string("expected \"") + kind + "\"");
  }
  const json& list = member(j, "models", "file");
  if (!list.is_array())
    throw ModelFormatError("models", list.dump().substr(0, 40), "expected an array");
  std::vector<NamedHmm<E>> out;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string where = "models[" + std::to_string(i) + "]";
    const json& name = member(list[i], "name", where);
    if (!name.is_string())
      throw ModelFormatError(where + ".name", name.dump(), "expected a string");
    Transitions t = read_transitions(list[i], where);
    E e = read_emission(member(list[i], "emission", where), where + ".emission",
                        static_cast<const E*>(nullptr));
    if (e.states() != t.size()) {
      throw ModelFormatError(where + ".emission", std::to_string(e.states()) + " states",
                             "must match the " + std::to_string(t.size()) + " of the transitions");
    }
    out.push_back({name.get<std::string>(), Hmm<E>{std::move(t), std::move(e)}});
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
