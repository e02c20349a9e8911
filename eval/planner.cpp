// semnav-eval planner: the human-aware global planner (core/nav/human_aware_planner.h) on the
// scenario of Cosgun & Christensen, section 6.1.2, Fig. 13. An office (built in code, 0.05 m
// cells) with a west hall (robot start) and an east hall (goal) joined by three corridors: left
// (north, 2 m wide), center (3 m, the shortest) and right (south, 2 m, the longest). Four people:
//   (a) persons 1 and 2 face each other at the upper side of the center corridor, person 3
//       stands nearby (beyond the pair cut-off), person 4 in a corner of the west hall -> the robot
//       takes the CENTER corridor and, passing near the pair, the dynamic refinement runs;
//   (b) person 3 joins the pair (a group of three across the corridor) -> LEFT;
//   (c) person 4 moves into the left corridor -> RIGHT.
// One set of options (the documented defaults) for all three. Writes planner.json (per
// configuration: corridor chosen, static/dynamic length, cost, min distance to a person, refined,
// groups, refined sections, and the best cost through each corridor with the other two closed)
// and planner_{a,b,c}.png (static path green, dynamic pink, people with facing arrows, group
// regions as rectangles). --quick runs the same (it takes well under a second).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>

#include "eval/experiment.h"
#include "eval/plot.h"
#include "semnav/core/nav/human_aware_planner.h"

namespace semnav::eval {

namespace {

constexpr double kPi = std::numbers::pi;

// Office geometry (m). Corridors run along x between the halls; a corridor is [y0, y1].
struct Office {
  double width = 28.0, height = 15.0, wall = 0.2, hall = 5.8;  // halls: x < wall+hall, mirrored
  struct Corridor {
    const char* name;
    double y0, y1;
  };
  Corridor corridors[3] = {{"left", 11.2, 13.2}, {"center", 6.0, 9.0}, {"right", 1.3, 3.3}};
  Eigen::Vector2d start{2.0, 7.5}, goal{26.0, 7.5};
  double band_x() const { return 0.5 * width; }  // where a path is classified
  double x0() const { return wall + hall; }
  double x1() const { return width - wall - hall; }
};

void FillRect(OccupancyGrid& g, double x0, double y0, double x1, double y1) {
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Eigen::Vector2d p = g.CellCenter(c, r);
      if (p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1)
        g.cells[static_cast<size_t>(r) * g.width + c] = OccupancyGrid::kOccupied;
    }
}

std::shared_ptr<OccupancyGrid> BuildOffice(const Office& o) {
  auto g = std::make_shared<OccupancyGrid>();
  g->resolution = 0.05;
  g->width = static_cast<int>(std::round(o.width / g->resolution));
  g->height = static_cast<int>(std::round(o.height / g->resolution));
  g->cells.assign(static_cast<size_t>(g->width) * g->height, OccupancyGrid::kFree);
  FillRect(*g, 0, 0, o.width, o.wall);
  FillRect(*g, 0, o.height - o.wall, o.width, o.height);
  FillRect(*g, 0, 0, o.wall, o.height);
  FillRect(*g, o.width - o.wall, 0, o.width, o.height);
  // Office blocks between the corridors (and between the outer corridors and the outer wall).
  const auto& c = o.corridors;
  FillRect(*g, o.x0(), 0, o.x1(), c[2].y0);
  FillRect(*g, o.x0(), c[2].y1, o.x1(), c[1].y0);
  FillRect(*g, o.x0(), c[1].y1, o.x1(), c[0].y0);
  FillRect(*g, o.x0(), c[0].y1, o.x1(), o.height);
  return g;
}

nav::Human Person(int id, double x, double y, double facing) {
  nav::Human h;
  h.id = id;
  h.position = {x, y};
  h.orientation = facing;
  return h;
}

struct Config {
  const char* name;
  const char* description;
  const char* expected;  // corridor
  std::vector<nav::Human> people;
};

std::vector<Config> Configs(const Office& o) {
  const double xm = o.band_x(), cy = 0.5 * (o.corridors[1].y0 + o.corridors[1].y1);
  const double ly = 0.5 * (o.corridors[0].y0 + o.corridors[0].y1);
  // Persons 1 and 2 talk (facing each other, 1.3 m apart) at the upper side of the center corridor.
  const nav::Human p1 = Person(1, xm - 1.0, cy + 0.8, 0.0), p2 = Person(2, xm + 0.3, cy + 0.8, kPi);
  // Person 3: (a) 3 m further on at the lower side (> pair cut-off from both); (b, c) joined,
  // facing the pair from the lower side (1.6 m from each).
  const nav::Human p3a = Person(3, xm + 3.0, cy - 0.6, kPi / 2),
                   p3b = Person(3, xm - 0.35, cy - 0.7, kPi / 2);
  // Person 4: (a, b) in the south-west corner of the west hall; (c) in the left corridor.
  const nav::Human p4a = Person(4, 1.0, 1.0, 0.0), p4c = Person(4, xm, ly, -kPi / 2);
  return {
      {"a",
       "pair talking in the center corridor, a third person nearby",
       "center",
       {p1, p2, p3a, p4a}},
      {"b", "the third person joins the pair", "left", {p1, p2, p3b, p4a}},
      {"c", "the fourth person moves into the left corridor", "right", {p1, p2, p3b, p4c}},
  };
}

// The corridor whose band the path crosses at x = band_x (first crossing), or "none".
std::string Classify(const Office& o, const std::vector<Eigen::Vector2d>& path) {
  const double x = o.band_x();
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d a = path[i], b = path[i + 1];
    if ((a.x() - x) * (b.x() - x) > 0.0 || a.x() == b.x()) continue;
    const double y = a.y() + (x - a.x()) / (b.x() - a.x()) * (b.y() - a.y());
    for (const auto& c : o.corridors)
      if (y >= c.y0 && y <= c.y1) return c.name;
    return "none";
  }
  return "none";
}

double MinDistanceToPeople(const std::vector<Eigen::Vector2d>& path,
                           const std::vector<nav::Human>& people) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& h : people)
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      const Eigen::Vector2d a = path[i], d = path[i + 1] - a;
      const double n2 = d.squaredNorm();
      const double t = n2 > 0.0 ? std::clamp((h.position - a).dot(d) / n2, 0.0, 1.0) : 0.0;
      best = std::min(best, (a + t * d - h.position).norm());
    }
  return best;
}

// Laser-like points closing a corridor across its width at x = band_x.
std::vector<Eigen::Vector2d> Closure(const Office& o, int corridor) {
  std::vector<Eigen::Vector2d> pts;
  for (double y = o.corridors[corridor].y0; y <= o.corridors[corridor].y1 + 1e-9; y += 0.05)
    pts.emplace_back(o.band_x(), y);
  return pts;
}

nlohmann::json PointsJson(const std::vector<Eigen::Vector2d>& pts) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& p : pts) a.push_back({p.x(), p.y()});
  return a;
}

std::vector<Pose2> Poses(const std::vector<Eigen::Vector2d>& pts) {
  std::vector<Pose2> out;
  for (const auto& p : pts) out.push_back({p.x(), p.y(), 0.0});
  return out;
}

// People as circles with a facing arrow, group regions as rectangles.
std::vector<PlotPolygon> Decorations(const std::vector<nav::Human>& people,
                                     const std::vector<nav::HumanGroup>& groups) {
  std::vector<PlotPolygon> out;
  for (const auto& g : groups) out.push_back({g.region, 200, 90, 0, true});
  for (const auto& h : people) {
    PlotPolygon body{{}, 0, 90, 230, true};
    for (int k = 0; k < 16; ++k) {
      const double a = 2 * kPi * k / 16;
      body.points.push_back(h.position + 0.25 * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
    out.push_back(body);
    const Eigen::Vector2d u(std::cos(h.orientation), std::sin(h.orientation)), v(-u.y(), u.x());
    const Eigen::Vector2d tip = h.position + 0.8 * u;
    out.push_back({{h.position, tip}, 0, 90, 230, false});
    out.push_back({{tip - 0.25 * u + 0.15 * v, tip, tip - 0.25 * u - 0.15 * v}, 0, 90, 230, false});
  }
  return out;
}

// The map and the planner options, into res.json.
void DescribeSetup(const Office& office, const OccupancyGrid& map, const nav::HumanAwarePlannerOptions& options,
                   ExperimentResult& res) {
  res.json["map"] = {{"width", map.width},
                     {"height", map.height},
                     {"resolution", map.resolution},
                     {"start", {office.start.x(), office.start.y()}},
                     {"goal", {office.goal.x(), office.goal.y()}},
                     {"band_x", office.band_x()}};
  for (const auto& c : office.corridors) res.json["corridors"][c.name] = {c.y0, c.y1};
  res.json["options"] = {{"robot_radius", options.robot_radius},
                         {"length_weight", options.astar.length_weight},
                         {"cost_weight", options.astar.cost_weight},
                         {"safety_amplitude", options.social.safety_amplitude},
                         {"safety_sigma", options.social.safety_sigma},
                         {"disturbance_amplitude", options.social.disturbance_amplitude},
                         {"pair_cutoff", options.social.pair_cutoff},
                         {"band_width", options.social.band_width},
                         {"refine_distance", options.refine_distance}};
}

// The best objective through each corridor (the other two closed by laser-like points).
nlohmann::json ViaCorridors(const nav::HumanAwarePlanner& planner, const Office& office, const Config& cfg) {
  nlohmann::json via = nlohmann::json::object();
  for (int k = 0; k < 3; ++k) {
    std::vector<Eigen::Vector2d> closed;
    for (int j = 0; j < 3; ++j)
      if (j != k) {
        auto c = Closure(office, j);
        closed.insert(closed.end(), c.begin(), c.end());
      }
    auto p = planner.Plan(office.start, office.goal, cfg.people, closed);
    via[office.corridors[k].name] =
        p ? nlohmann::json{{"cost", p->cost}, {"length", p->static_length}}
          : nlohmann::json{{"error", p.error().message}};
  }
  return via;
}

// Everything measured for one configuration.
struct ConfigOutcome {
  const Config& cfg;
  const nav::HumanAwarePlan& plan;
  std::string corridor, static_corridor;
  nlohmann::json via;
  double min_static = 0, min_dynamic = 0, ms = 0;
};

nlohmann::json ConfigJson(const ConfigOutcome& o) {
  const auto& cfg = o.cfg;
  const auto& plan = o.plan;
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& g : plan.groups) {
    nlohmann::json ids = nlohmann::json::array();
    for (int m : g.members) ids.push_back(cfg.people[m].id);
    groups.push_back({{"members", ids}, {"region", PointsJson(g.region)}});
  }
  nlohmann::json sections = nlohmann::json::array();
  for (const auto& s : plan.sections)
    sections.push_back(
        {{"begin", s.begin}, {"end", s.end}, {"replaced", s.replaced}, {"note", s.note}});
  nlohmann::json people = nlohmann::json::array();
  for (const auto& h : cfg.people)
    people.push_back({{"id", h.id},
                      {"position", {h.position.x(), h.position.y()}},
                      {"orientation", h.orientation}});
  return {{"name", cfg.name},
          {"description", cfg.description},
          {"expected", cfg.expected},
          {"corridor", o.corridor},
          {"static_corridor", o.static_corridor},
          {"static_length", plan.static_length},
          {"dynamic_length", plan.length},
          {"cost", plan.cost},
          {"expansions", plan.expansions},
          {"min_distance_static", o.min_static},
          {"min_distance_dynamic", o.min_dynamic},
          {"refined", plan.refined},
          {"sections", sections},
          {"groups", groups},
          {"people", people},
          {"via_corridor", o.via},
          {"plan_ms", o.ms},
          {"static_path", PointsJson(plan.static_path)},
          {"dynamic_path", PointsJson(plan.dynamic_path)}};
}

// Table rows and checks of one configuration.
void ReportConfig(const ConfigOutcome& o, ExperimentResult& res) {
  const auto& cfg = o.cfg;
  const auto& plan = o.plan;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "%s (expected %s), static %.2f m, dynamic %.2f m, min dist %.2f m, %s, %zu "
                "group(s), %.0f ms",
                o.corridor.c_str(), cfg.expected, plan.static_length, plan.length, o.min_dynamic,
                plan.refined ? "refined" : "not refined", plan.groups.size(), o.ms);
  res.table.push_back({std::string("config ") + cfg.name, buf});
  std::snprintf(buf, sizeof buf, "left %.2f, center %.2f, right %.2f",
                o.via["left"].value("cost", -1.0), o.via["center"].value("cost", -1.0),
                o.via["right"].value("cost", -1.0));
  res.table.push_back({std::string("  cost via corridor ") + cfg.name, buf});

  const bool sfm_ok = std::all_of(plan.sections.begin(), plan.sections.end(),
                                  [](const nav::RefinedSection& s) { return s.replaced; });
  res.checks.push_back({std::string("(") + cfg.name + ") takes the " + cfg.expected + " corridor",
                        o.corridor == cfg.expected && o.static_corridor == cfg.expected,
                        "dynamic " + o.corridor + ", static " + o.static_corridor});
  if (std::string(cfg.name) == "a")
    res.checks.push_back({"(a) the dynamic refinement runs near the pair and replaces it",
                          plan.refined && !plan.sections.empty() && sfm_ok,
                          std::to_string(plan.sections.size()) + " section(s)"});
  else
    res.checks.push_back({std::string("(") + cfg.name + ") no refinement (far from groups)",
                          !plan.refined, plan.refined ? "refined" : "not refined"});
}

// Plans one configuration, appends its JSON to configs, plots it and reports it.
Status RunConfig(const EvalContext& ctx, const nav::HumanAwarePlanner& planner, const Office& office,
                 const OccupancyGrid& map, const Config& cfg, nlohmann::json& configs, ExperimentResult& res) {
  const auto t0 = std::chrono::steady_clock::now();
  auto plan = planner.Plan(office.start, office.goal, cfg.people);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!plan) return std::unexpected(plan.error());
  ConfigOutcome o{cfg, *plan, Classify(office, plan->dynamic_path), Classify(office, plan->static_path),
                  ViaCorridors(planner, office, cfg)};
  o.min_static = MinDistanceToPeople(plan->static_path, cfg.people);
  o.min_dynamic = MinDistanceToPeople(plan->dynamic_path, cfg.people);
  o.ms = ms;
  configs.push_back(ConfigJson(o));

  const std::string plot =
      (std::filesystem::path(ctx.out_dir) / (std::string("planner_") + cfg.name + ".png"))
          .string();
  const std::string title = std::string("(") + cfg.name + ") " + cfg.description + ": " +
                            o.corridor + (plan->refined ? ", refined" : "");
  if (auto s = PlotPathsOnGrid(map,
                               {{"static path", Poses(plan->static_path), 0, 170, 0},
                                {"dynamic path", Poses(plan->dynamic_path), 147, 20, 255}},
                               title, plot, Decorations(cfg.people, plan->groups));
      !s)
    return std::unexpected(s.error());
  res.plots.push_back(plot);
  ReportConfig(o, res);
  return {};
}

}  // namespace

Result<ExperimentResult> RunPlanner(const EvalContext& ctx) {
  const Office office;
  const auto map = BuildOffice(office);
  const nav::HumanAwarePlannerOptions options;  // the documented defaults, for every configuration
  auto planner = nav::HumanAwarePlanner::Create(map, options);
  if (!planner) return std::unexpected(planner.error());
  std::filesystem::create_directories(ctx.out_dir);

  ExperimentResult res;
  DescribeSetup(office, *map, options, res);

  // Without people: the shortest route, through the center.
  auto bare = planner->Plan(office.start, office.goal, {});
  if (!bare) return std::unexpected(bare.error());
  res.json["no_people"] = {{"corridor", Classify(office, bare->static_path)},
                           {"length", bare->static_length}};
  res.checks.push_back({"without people the robot takes the shortest (center) corridor",
                        Classify(office, bare->static_path) == "center",
                        Classify(office, bare->static_path)});

  nlohmann::json configs = nlohmann::json::array();
  for (const Config& cfg : Configs(office))
    if (auto s = RunConfig(ctx, *planner, office, *map, cfg, configs, res); !s) return std::unexpected(s.error());
  res.json["configurations"] = configs;
  return res;
}

}  // namespace semnav::eval
