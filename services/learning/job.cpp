#include "job.hpp"

#include <cctype>
#include <fstream>
#include <stdexcept>

namespace pbd::learning_service {

bool terminal(const std::string& state) { return state == kSucceeded || state == kFailed; }

bool valid_job_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (const char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '.' && c != '-')
      return false;
  }
  return id != "." && id != "..";
}

void save_record(const Job& job) {
  const nlohmann::json j = {{"format", "pbd.job"},
                            {"format_version", 1},
                            {"id", job.id},
                            {"bundle_path", job.bundle_path},
                            {"job_dir", job.job_dir},
                            {"rate", job.rate},
                            {"attempts", job.attempts},
                            {"state", job.state},
                            {"progress", job.progress},
                            {"stage", job.stage},
                            {"message", job.message},
                            {"model_id", job.model_id},
                            {"model_version", job.model_version},
                            {"detail", job.detail}};
  const std::filesystem::path file = std::filesystem::path(job.job_dir) / "job.json";
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << j.dump(1) << "\n";
    if (!f) throw std::runtime_error("cannot write the job record " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

std::optional<Job> load_record(const std::filesystem::path& file) {
  std::ifstream f(file);
  if (!f) return std::nullopt;
  const auto j = nlohmann::json::parse(f, nullptr, false);
  if (!j.is_object() || j.value("format", "") != "pbd.job") return std::nullopt;
  try {
    Job job;
    job.id = j.at("id").get<std::string>();
    job.bundle_path = j.at("bundle_path").get<std::string>();
    job.job_dir = j.at("job_dir").get<std::string>();
    job.rate = j.at("rate").get<double>();
    job.attempts = j.at("attempts").get<int>();
    job.state = j.at("state").get<std::string>();
    job.progress = j.at("progress").get<double>();
    job.stage = j.at("stage").get<std::string>();
    job.message = j.at("message").get<std::string>();
    job.model_id = j.at("model_id").get<std::string>();
    job.model_version = j.at("model_version").get<int>();
    job.detail = j.at("detail");
    if (!valid_job_id(job.id)) return std::nullopt;
    return job;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

}  // namespace pbd::learning_service
