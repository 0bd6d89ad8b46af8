#include "plan_report.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pbd/api/html.hpp"

namespace pbd::gateway {

using nlohmann::json;

namespace {

std::string e(const std::string& s) { return api::html_escape(s); }

/// A JSON string, or "–" for null or another type.
std::string text(const json& j) {
  return j.is_string() ? e(j.get<std::string>()) : std::string("–");
}

double number(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

std::string mm(const json& v) {
  if (!v.is_array() || v.size() != 3) return "–";
  return api::format_number("%.0f", v[0].get<double>() * 1000) + ", " +
         api::format_number("%.0f", v[1].get<double>() * 1000) + ", " +
         api::format_number("%.0f", v[2].get<double>() * 1000);
}

/// Seconds the motion's trajectory lasts (its last point's time_from_start).
double motion_duration(const json& m) {
  const json& t = m.value("trajectory", json());
  if (!t.is_object() || !t.contains("points") || t.at("points").empty()) return 0;
  const json& last = t.at("points").back().value("time_from_start", json());
  if (last.is_number()) return last.get<double>();
  if (last.is_object()) return number(last, "sec") + number(last, "nanosec") * 1e-9;
  return 0;
}

/// The execution check as a picture: for each goal, in the table plane
/// (x right, y up) around its reference object (the cross at the centre),
/// where the model put the object (blue circle) and where the execution
/// left it (green dot when within tolerance, red otherwise).
std::string goals_svg(const json& goals) {
  double r = 0.05;  // half the shown square, m: at least 5 cm
  for (const auto& g : goals) {
    for (const char* k : {"expected", "actual"}) {
      const json& v = g.value(k, json());
      if (v.is_array() && v.size() == 3)
        r = std::max({r, std::abs(v[0].get<double>()) * 1.2, std::abs(v[1].get<double>()) * 1.2});
    }
  }
  const int size = 220, half = size / 2;
  const auto px = [&](double x) { return api::format_number("%.1f", half + x / r * (half - 10)); };
  const auto py = [&](double y) { return api::format_number("%.1f", half - y / r * (half - 10)); };
  std::ostringstream s;
  s << "<svg width='" << size << "' height='" << size << "' role='img' aria-label='execution check'"
    << " style='border:1px solid #ddd;margin:2px'>"
    << "<line x1='" << half - 6 << "' y1='" << half << "' x2='" << half + 6 << "' y2='" << half
    << "' stroke='#444'/>"
    << "<line x1='" << half << "' y1='" << half - 6 << "' x2='" << half << "' y2='" << half + 6
    << "' stroke='#444'/>"
    << "<text x='4' y='14' font-size='11'>±" << api::format_number("%.0f", r * 1000)
    << " mm around the reference</text>";
  for (const auto& g : goals) {
    const json& ex = g.value("expected", json());
    const json& ac = g.value("actual", json());
    const std::string title = "step " + std::to_string(g.value("step", -1)) + ": " +
                              e(g.value("object", "")) + " relative to " +
                              e(g.value("reference", ""));
    if (ex.is_array() && ex.size() == 3) {
      s << "<circle cx='" << px(ex[0].get<double>()) << "' cy='" << py(ex[1].get<double>())
        << "' r='7' fill='none' stroke='#2a5db0' stroke-width='2'><title>" << title
        << ": expected</title></circle>";
    }
    if (ac.is_array() && ac.size() == 3) {
      s << "<circle cx='" << px(ac[0].get<double>()) << "' cy='" << py(ac[1].get<double>())
        << "' r='4' fill='" << (g.value("ok", false) ? "#2e9d3a" : "#d33") << "'><title>" << title
        << ": after execution</title></circle>";
    }
  }
  s << "</svg>";
  return s.str();
}

void plan_block(std::ostringstream& h, const json& doc) {
  const std::string id = doc.value("id", "");
  h << "<div class='plan'><h3>Plan <a href='/v1/plans/" << e(id) << "'>" << e(id)
    << "</a>: " << e(doc.value("state", "")) << "</h3>\n";
  const json& p = doc.value("plan", json());
  if (!p.is_object()) {
    const json& err = doc.value("error", json());
    if (err.is_object()) h << "<p>" << text(err.value("message", json())) << "</p>\n";
    h << "</div>\n";
    return;
  }
  h << "<p>Scene: " << text(p.value("scene_source", json())) << ". "
    << (p.value("complete", false) ? "Every action planned" : "Not every action planned")
    << "; planned in " << api::format_number("%.2f", number(p, "planning_time_s"))
    << " s, the motion lasts " << api::format_number("%.1f", number(p, "duration_s"))
    << " s.</p>\n";
  const json& fallbacks = p.value("fallbacks", json::array());
  if (fallbacks.empty()) {
    h << "<p>Planned exactly as the model says: no attribute dropped.</p>\n";
  } else {
    h << "<p>Fallbacks taken (lowest priority first):</p>\n<ul>\n";
    for (const auto& f : fallbacks) h << "<li>" << text(f) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<table><tr><th>model object</th><th>label</th><th>scene object</th><th>hue "
       "distance</th><th>size difference</th></tr>\n";
  for (const auto& b : p.value("binding", json::array())) {
    h << "<tr><td>" << text(b.value("model_object", json())) << "</td><td>"
      << text(b.value("label", json())) << "</td><td>" << text(b.value("scene_object", json()))
      << "</td><td>" << api::format_number("%.3f", number(b, "hue_distance")) << "</td><td>"
      << api::format_number("%.3f", number(b, "size_difference")) << "</td></tr>\n";
  }
  h << "</table>\n<table><tr><th>#</th><th>action</th><th>hand: model → "
       "used</th><th>object</th><th>done</th>"
       "<th>motions (s)</th><th>dropped</th></tr>\n";
  for (const auto& a : p.value("actions", json::array())) {
    std::string motions;
    for (const auto& m : a.value("motions", json::array())) {
      motions += (motions.empty() ? "" : ", ") + e(m.value("kind", "")) + " " +
                 api::format_number("%.1f", motion_duration(m));
    }
    std::string dropped;
    for (const auto& d : a.value("dropped", json::array())) {
      dropped += (dropped.empty() ? "" : "<br>") + std::string("<b>") +
                 text(d.value("attribute", json())) + "</b>: " + text(d.value("reason", json()));
    }
    h << "<tr><td>" << a.value("index", -1) << "</td><td>" << text(a.value("symbol", json()))
      << "</td><td>" << text(a.value("hand", json())) << " → " << text(a.value("hand_used", json()))
      << "</td><td>" << text(a.value("object_model", json())) << "</td><td>"
      << (a.value("done", false) ? "yes" : "no") << "</td><td>" << (motions.empty() ? "–" : motions)
      << "</td><td>" << (dropped.empty() ? "–" : dropped) << "</td></tr>\n";
  }
  h << "</table>\n";
  const json& ex = p.value("execution", json());
  if (ex.is_object()) {
    h << "<p>Kinematic execution: "
      << (ex.value("goal_reached", false) ? "the goal is reached"
                                          : "the goal is <b>not</b> reached")
      << ".</p>\n";
    const json& goals = ex.value("goals", json::array());
    h << goals_svg(goals)
      << "\n<table><tr><th>step</th><th>object</th><th>reference</th><th>expected, mm</th>"
         "<th>after execution, mm</th><th>error, mm</th><th>ok</th></tr>\n";
    for (const auto& g : goals) {
      const json& err = g.value("error_m", json());
      h << "<tr><td>" << g.value("step", -1) << "</td><td>" << text(g.value("object", json()))
        << "</td><td>" << text(g.value("reference", json())) << "</td><td>"
        << mm(g.value("expected", json())) << "</td><td>" << mm(g.value("actual", json()))
        << "</td><td>"
        << (err.is_number() ? api::format_number("%.0f", err.get<double>() * 1000) : "–")
        << "</td><td>" << (g.value("ok", false) ? "yes" : "no") << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  h << "</div>\n";
}

}  // namespace

std::vector<json> plans_of_model(const std::vector<json>& plan_docs, const std::string& model_id,
                                 int version) {
  std::vector<json> out;
  for (const auto& d : plan_docs) {
    const json& p = d.value("plan", json());
    if (!p.is_object() || !p.contains("model")) continue;
    const json& m = p.at("model");
    if (m.value("id", "") == model_id && m.value("version", -1) == version) out.push_back(d);
  }
  std::sort(out.begin(), out.end(),
            [](const json& a, const json& b) { return a.value("id", "") < b.value("id", ""); });
  return out;
}

std::string plans_section_html(const std::vector<json>& plans) {
  std::ostringstream h;
  h << "<h2>Plans made from this task</h2>\n";
  if (plans.empty()) {
    h << "<p>None yet: <code>POST /v1/tasks</code> (or <code>pbdctl task run</code>) with this "
         "model and a scene plans it; "
         "each plan then appears here.</p>\n";
  }
  for (const auto& d : plans) plan_block(h, d);
  return h.str();
}

std::string insert_before_body_end(std::string page, const std::string& section) {
  const auto at = page.rfind("</body>");
  if (at == std::string::npos) return page + section;
  page.insert(at, section);
  return page;
}

}  // namespace pbd::gateway
