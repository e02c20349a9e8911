// semnav-eval movingai MAP SCEN [MAP SCEN]...: the static grid planner (core/nav/grid_astar.h)
// on Moving AI Lab benchmark scenarios (../shared/data/movingai, see ../shared/data/README.md:
// THeK3nger/movingai-rust tests, Jiaoyang-Li/MAPF-LNS). Every problem is solved with an empty
// cost layer and no corner cutting; its path length (cells) must equal the scenario's
// optimal_length within 1e-4. Writes movingai.json {problems, mismatches, max_abs_error,
// ms_per_query, files: [...]} and prints a table; any mismatch fails a check (exit 1).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "eval/experiment.h"
#include "semnav/core/nav/grid_astar.h"
#include "semnav/core/nav/movingai.h"

namespace semnav::eval {

Result<ExperimentResult> RunMovingAi(const EvalContext& ctx) {
  if (ctx.args.empty() || ctx.args.size() % 2 != 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "usage: semnav-eval movingai MAP SCEN [MAP SCEN]...");
  constexpr double kTolerance = 1e-4;
  ExperimentResult res;
  res.json["files"] = nlohmann::json::array();
  int problems = 0, mismatches = 0, failures = 0;
  double max_err = 0.0, total_ms = 0.0;
  for (size_t i = 0; i < ctx.args.size(); i += 2) {
    auto map = nav::LoadMovingAiMap(ctx.args[i]);
    if (!map) return std::unexpected(map.error());
    auto scen = nav::LoadMovingAiScenario(ctx.args[i + 1]);
    if (!scen) return std::unexpected(scen.error());
    const std::string name = std::filesystem::path(ctx.args[i]).filename().string();
    int file_mismatches = 0;
    double file_max = 0.0, file_ms = 0.0;
    nlohmann::json bad = nlohmann::json::array();
    for (const auto& pr : *scen) {
      ++problems;
      const auto t0 = std::chrono::steady_clock::now();
      auto path = nav::PlanGridPath(*map, pr.start, pr.goal);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      file_ms += ms;
      const double err = path ? std::abs(path->length - pr.optimal_length)
                              : std::numeric_limits<double>::infinity();
      if (!path) ++failures;
      file_max = std::max(file_max, err);
      if (!(err <= kTolerance) || pr.map_width != map->width || pr.map_height != map->height) {
        ++file_mismatches;
        if (bad.size() < 20)
          bad.push_back({{"start", {pr.start.x(), pr.start.y()}},
                         {"goal", {pr.goal.x(), pr.goal.y()}},
                         {"optimal_length", pr.optimal_length},
                         {"length", path ? nlohmann::json(path->length) : nlohmann::json()},
                         {"error", path ? "" : path.error().message}});
      }
    }
    const double ms_q = scen->empty() ? 0.0 : file_ms / static_cast<double>(scen->size());
    res.json["files"].push_back({{"map", name},
                                 {"scen", std::filesystem::path(ctx.args[i + 1]).filename().string()},
                                 {"width", map->width},
                                 {"height", map->height},
                                 {"problems", scen->size()},
                                 {"mismatches", file_mismatches},
                                 {"max_abs_error", file_max},
                                 {"ms_per_query", ms_q},
                                 {"mismatched", bad}});
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu problems, %d mismatches, max |err| %.2e, %.4f ms/query",
                  scen->size(), file_mismatches, file_max, ms_q);
    res.table.push_back({name, buf});
    mismatches += file_mismatches;
    max_err = std::max(max_err, file_max);
    total_ms += file_ms;
  }
  const double ms_per_query = problems > 0 ? total_ms / problems : 0.0;
  res.json["problems"] = problems;
  res.json["mismatches"] = mismatches;
  res.json["max_abs_error"] = max_err;
  res.json["ms_per_query"] = ms_per_query;
  res.json["tolerance"] = kTolerance;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%d problems, %d mismatches, max |err| %.2e, %.4f ms/query",
                problems, mismatches, max_err, ms_per_query);
  res.table.push_back({"total", buf});
  res.checks.push_back({"every path length equals optimal_length within 1e-4", mismatches == 0,
                        std::to_string(mismatches) + " of " + std::to_string(problems) +
                            " mismatched (" + std::to_string(failures) + " without a path)"});
  res.checks.push_back({"at least one problem", problems > 0, std::to_string(problems)});
  return res;
}

}  // namespace semnav::eval
