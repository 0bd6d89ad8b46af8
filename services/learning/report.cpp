#include "report.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pbd/api/html.hpp"
#include "pbd/learning/tasks/abstraction.hpp"

namespace pbd::learning_service {

namespace {

std::string mm(const Eigen::Vector3d& p) {
  return api::format_number("%.0f", p.x() * 1000) + ", " +
         api::format_number("%.0f", p.y() * 1000) + ", " + api::format_number("%.0f", p.z() * 1000);
}

// The 12 hue bins as bars, each in its own hue.
std::string hue_svg(const std::array<double, api::kHueBins>& h) {
  std::ostringstream s;
  s << "<svg width='180' height='50' role='img' aria-label='hue histogram'>";
  for (int i = 0; i < api::kHueBins; ++i) {
    const double v = std::clamp(h[static_cast<std::size_t>(i)], 0.0, 1.0);
    s << "<rect x='" << i * 15 << "' y='" << api::format_number("%.1f", 48 - 46 * v)
      << "' width='13' height='" << api::format_number("%.1f", 46 * v + 1) << "' fill='hsl("
      << (i * 30 + 15) << ",80%,50%)'><title>bin " << i << ": " << api::format_number("%.3f", v)
      << "</title></rect>";
  }
  s << "</svg>";
  return s.str();
}

// A picture path as the page links it: relative to the job directory.
std::string relative_to(const std::string& file, const std::filesystem::path& dir) {
  const std::filesystem::path p(file);
  if (p.is_relative()) return p.generic_string();
  std::error_code ec;
  const auto rel = std::filesystem::relative(p, dir, ec);
  return ec || rel.empty() ? p.generic_string() : rel.generic_string();
}

// Short for api::html_escape: the page escapes every text it shows.
std::string e(const std::string& text) { return api::html_escape(text); }

// The page's head, title and summary, and the task in words.
void write_head(std::ostringstream& h, const Job& job, const api::TaskModel& model,
                std::size_t aps) {
  h << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>pbd job " << e(job.id)
    << "</title>"
    << "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
       "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}"
       "th{background:#f3f3f3}img{max-width:280px;margin:2px;border:1px solid #ddd}.ap{margin:1em "
       "0}</style>"
       "</head><body>\n";
  h << "<h1>Job " << e(job.id) << ": " << e(model.name) << "</h1>\n";
  h << "<p>Model <b>" << e(model.id) << "</b> version " << model.version << ", from "
    << e(job.bundle_path) << ". " << model.actions.size() << " hand actions, "
    << model.objects.size() << " objects, " << aps << " attention points.</p>\n";

  h << "<h2>The task</h2>\n<ol>\n";
  for (const auto& line : learning::describe(model)) h << "<li>" << e(line) << "</li>\n";
  h << "</ol>\n";
}

// The hand actions as a table, with their attributes' priorities.
void write_actions(std::ostringstream& h, const api::TaskModel& model) {
  h << "<h2>Hand actions</h2>\n<table><tr><th>#</th><th>time, "
       "s</th><th>action</th><th>hand</th><th>object</th>"
       "<th>position, mm (table frame)</th><th>priorities: time / action / hand / position / "
       "object</th></tr>\n";
  for (std::size_t i = 0; i < model.actions.size(); ++i) {
    const auto& a = model.actions[i];
    const auto* obj = a.object_model.value ? model.find_object(*a.object_model.value) : nullptr;
    h << "<tr><td>" << i << "</td><td>" << api::format_number("%.2f", a.time_stamp.value.start_s)
      << "–" << api::format_number("%.2f", a.time_stamp.value.stop_s) << "</td><td>"
      << e(std::string(api::to_string(a.action_symbol.value))) << "</td><td>"
      << e(std::string(api::to_string(a.hand.value))) << "</td><td>"
      << (obj != nullptr ? e(obj->id + " (" + obj->label + ")") : std::string("–")) << "</td><td>"
      << mm(a.position.value) << "</td><td>" << a.time_stamp.priority << " / "
      << a.action_symbol.priority << " / " << a.hand.priority << " / " << a.position.priority
      << " / " << a.object_model.priority << "</td></tr>\n";
  }
  h << "</table>\n";
}

// The three best shape-template matches of `o`, "cup 0.41, bowl 0.20, ...".
std::string best_shapes(const api::ObjectModel& o) {
  std::vector<std::size_t> order(o.shape_histogram.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return o.shape_histogram[a] > o.shape_histogram[b];
  });
  std::string shapes;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, order.size()); ++k) {
    const std::size_t j = order[k];
    const std::string name =
        j < o.shape_templates.size() ? o.shape_templates[j] : std::to_string(j);
    shapes += (shapes.empty() ? "" : ", ") + name + " " +
              api::format_number("%.2f", o.shape_histogram[j]);
  }
  return shapes;
}

void write_objects(std::ostringstream& h, const api::TaskModel& model) {
  h << "<h2>Objects</h2>\n<table><tr><th>id</th><th>label</th><th>size, mm</th><th>hue "
       "histogram</th>"
       "<th>best shape matches</th></tr>\n";
  for (const auto& o : model.objects) {
    const std::string shapes = best_shapes(o);
    h << "<tr><td>" << e(o.id) << "</td><td>" << e(o.label) << "</td><td>" << mm(o.dimensions)
      << "</td><td>" << hue_svg(o.hue_histogram) << "</td><td>"
      << (shapes.empty() ? "–" : e(shapes)) << "</td></tr>\n";
  }
  h << "</table>\n";
}

// Each attention point with perception's note and pictures.
void write_attention_points(std::ostringstream& h, const std::filesystem::path& dir,
                            const std::vector<learning::AttentionRequest>& aps,
                            const std::map<int, std::vector<std::string>>& pictures,
                            const std::map<int, std::string>& notes) {
  h << "<h2>Attention points</h2>\n";
  for (const auto& r : aps) {
    h << "<div class='ap'><h3>AP " << r.index << ": " << api::format_number("%.2f", r.ap.stamp_s)
      << " s, " << e(std::string(api::to_string(r.ap.hand))) << " hand at " << mm(r.ap.position)
      << " mm</h3>\n";
    if (const auto it = notes.find(r.index); it != notes.end())
      h << "<p>" << e(it->second) << "</p>\n";
    if (const auto it = pictures.find(r.index); it != pictures.end()) {
      for (const auto& file : it->second) {
        const std::string rel = relative_to(file, dir);
        h << "<a href='" << e(rel) << "'><img src='" << e(rel) << "' alt='" << e(rel) << "'></a>";
      }
      h << "\n";
    }
    h << "</div>\n";
  }
}

}  // namespace

void write_report(const Job& job, const api::TaskModel& model,
                  const std::vector<learning::AttentionRequest>& aps,
                  const std::map<int, std::vector<std::string>>& pictures,
                  const std::map<int, std::string>& notes) {
  std::ostringstream h;
  write_head(h, job, model, aps.size());
  write_actions(h, model);
  write_objects(h, model);
  const std::filesystem::path dir(job.job_dir);
  write_attention_points(h, dir, aps, pictures, notes);
  h << "</body></html>\n";

  const std::filesystem::path file = dir / "report.html";
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << h.str();
    if (!f) throw std::runtime_error("cannot write the report " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

}  // namespace pbd::learning_service
