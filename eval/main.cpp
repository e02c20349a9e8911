// semnav-eval: the one command for the paper's experiments and the real-data checks.
//   semnav-eval EXPERIMENT [--out DIR] [--seed N] [--quick] [--NAME VALUE]...
//   semnav-eval --list
// Writes DIR/EXPERIMENT.json plus PNG plots and prints a table. Exit code 0 when every check
// passed, 1 when a check failed, 2 on usage or run errors.
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

#include "eval/experiment.h"

namespace {

constexpr const char* kUsage =
    R"(Usage: semnav-eval EXPERIMENT [--out DIR] [--seed N] [--quick] [--NAME VALUE]...
       semnav-eval --list

  --out DIR       output directory (default ./results); writes DIR/EXPERIMENT.json and PNG plots
  --seed N        simulator seed (default 1)
  --quick         a shorter run (for tests)
  --bag FILE      an input bag (legs, train-legs, tracking)
  --NAME VALUE    an option of the experiment (tracking: --labels, --scan-topic, --odom-topic,
                  --min-angle, --max-angle, --model; see --list)
)";

// Parses argv into ctx and name; returns an exit code when the program should stop now
// (--help, --list, a usage error), -1 to go on.
int ParseArgs(int argc, char** argv, semnav::eval::EvalContext& ctx, std::string& name) {
  using namespace semnav::eval;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--list") {
      for (const auto& e : Experiments()) std::cout << e.name << "\t" << e.description << "\n";
      return 0;
    } else if (a == "--out" && i + 1 < argc) {
      ctx.out_dir = argv[++i];
    } else if (a == "--seed" && i + 1 < argc) {
      const std::string_view v = argv[++i];
      const auto r = std::from_chars(v.data(), v.data() + v.size(), ctx.seed);
      if (r.ec != std::errc() || r.ptr != v.data() + v.size()) {
        std::cerr << "semnav-eval: --seed must be a non-negative integer\n";
        return 2;
      }
    } else if (a == "--bag" && i + 1 < argc) {
      ctx.args.emplace_back(argv[++i]);  // `legs --bag FILE`: same as a positional argument
    } else if (a == "--quick") {
      ctx.quick = true;
    } else if (!a.empty() && a[0] != '-' && name.empty()) {
      name = a;
    } else if (!a.empty() && a[0] != '-') {
      ctx.args.emplace_back(a);  // experiment arguments, e.g. `planes FILE.pcd...`
    } else if (a.size() > 2 && a.starts_with("--") && i + 1 < argc) {
      ctx.options.emplace_back(std::string(a.substr(2)), argv[++i]);  // checked in main
    } else {
      std::cerr << "semnav-eval: unexpected argument '" << a << "'\n" << kUsage;
      return 2;
    }
  }
  return -1;
}

// Adds checks/passed/plots to the result's JSON; returns whether every check passed.
bool FinishJson(semnav::eval::ExperimentResult& result) {
  bool passed = true;
  nlohmann::json checks = nlohmann::json::array();
  for (const auto& c : result.checks) {
    passed = passed && c.passed;
    checks.push_back({{"name", c.name}, {"passed", c.passed}, {"detail", c.detail}});
  }
  result.json["checks"] = checks;
  result.json["passed"] = passed;
  if (!result.targets.empty()) {
    nlohmann::json targets = nlohmann::json::array();
    bool met = true;
    for (const auto& t : result.targets) {
      met = met && t.passed;
      targets.push_back({{"name", t.name}, {"met", t.passed}, {"detail", t.detail}});
    }
    result.json["targets"] = targets;
    result.json["targets_met"] = met;
  }
  result.json["plots"] = result.plots;
  return passed;
}

void PrintReport(const semnav::eval::EvalContext& ctx, const std::string& name,
                 const semnav::eval::ExperimentResult& result,
                 const std::filesystem::path& json_path) {
  std::size_t width = 10;
  for (const auto& [k, v] : result.table) width = std::max(width, k.size());
  std::cout << "semnav-eval " << name << " (seed " << ctx.seed << (ctx.quick ? ", quick" : "")
            << ")\n";
  for (const auto& [k, v] : result.table)
    std::cout << "  " << k << std::string(width - k.size() + 2, ' ') << v << "\n";
  std::cout << "  checks:\n";
  for (const auto& c : result.checks)
    std::cout << "    [" << (c.passed ? "pass" : "FAIL") << "] " << c.name << ": " << c.detail
              << "\n";
  if (!result.targets.empty()) std::cout << "  targets (reported, not checked):\n";
  for (const auto& t : result.targets)
    std::cout << "    [" << (t.passed ? "met" : "NOT MET") << "] " << t.name << ": " << t.detail
              << "\n";
  std::cout << "  wrote " << json_path.string();
  for (const auto& p : result.plots) std::cout << ", " << p;
  std::cout << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace semnav::eval;
  EvalContext ctx;
  std::string name;
  if (const int rc = ParseArgs(argc, argv, ctx, name); rc >= 0) return rc;
  if (name.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  const Experiment* exp = nullptr;
  for (const auto& e : Experiments())
    if (e.name == name) exp = &e;
  if (!exp) {
    std::cerr << "semnav-eval: unknown experiment '" << name << "' (see --list)\n";
    return 2;
  }
  for (const auto& [option, value] : ctx.options)
    if (std::find(exp->options.begin(), exp->options.end(), option) == exp->options.end()) {
      std::cerr << "semnav-eval: " << name << " takes no option --" << option << "\n" << kUsage;
      return 2;
    }

  auto result = exp->run(ctx);
  if (!result) {
    std::cerr << "semnav-eval " << name << ": " << semnav::ErrorCodeName(result.error().code)
              << ": " << result.error().message << "\n";
    return 2;
  }
  const bool passed = FinishJson(*result);

  std::filesystem::create_directories(ctx.out_dir);
  const auto json_path = std::filesystem::path(ctx.out_dir) / (name + ".json");
  {
    std::ofstream out(json_path);
    out << result->json.dump(2) << "\n";
    if (!out) {
      std::cerr << "semnav-eval: cannot write " << json_path << "\n";
      return 2;
    }
  }
  PrintReport(ctx, name, *result, json_path);
  return passed ? 0 : 1;
}
