// semnav-eval experiments: each writes DIR/<name>.json (+ PNG plots) and prints a table.
// Evaluation code may read simulator ground truth to score; the core never does.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "semnav/core/status.h"

namespace semnav::eval {

struct EvalContext {
  std::string out_dir = "results";  // where EXPERIMENT.json and plots go
  std::uint64_t seed = 1;           // simulator seed
  bool quick = false;               // a shorter run, for tests
  std::vector<std::string> args;    // positional arguments after EXPERIMENT (e.g. input files)
  // Experiment options `--NAME VALUE` (NAME without the dashes), in command-line order; only
  // the names the experiment lists in Experiment::options are accepted.
  std::vector<std::pair<std::string, std::string>> options;
};

// One pass/fail expectation of an experiment, reported in the JSON and the table.
struct Check {
  std::string name;
  bool passed = false;
  std::string detail;
};

struct ExperimentResult {
  nlohmann::json json;               // written to DIR/<name>.json (checks are added)
  std::vector<Check> checks;
  // Goals the experiment measures against but does not (yet) meet, reported as met / not met
  // in the JSON ("targets") and the table without deciding the exit status. An experiment
  // with targets also has checks that decide it: that its figures stay where they were
  // measured, so a regression fails while a goal still open is visible, not a silent skip.
  std::vector<Check> targets;
  std::vector<std::string> plots;    // paths of PNG files written
  std::vector<std::pair<std::string, std::string>> table;  // (quantity, value) rows printed
};

struct Experiment {
  std::string name;
  std::string description;
  std::function<Result<ExperimentResult>(const EvalContext&)> run;
  std::vector<std::string> options = {};  // the `--NAME VALUE` options it takes (NAME only)
};

// Experiment arguments of the form NAME=VALUE with a finite number VALUE, in order;
// kInvalidArgument naming the first argument that is not.
Result<std::vector<std::pair<std::string, double>>> ParseNumericOverrides(
    const std::vector<std::string>& args);

// The bytes of the file at `path`; empty when it cannot be read.
std::string ReadFileBytes(const std::string& path);

// The check that a shipped file, config/<name>, is byte for byte what this run wrote: `shipped`
// is the shipped file's content read before the run wrote anything (`--out config` overwrites
// it), `written` the content the run wrote; `refresh` is the command that makes it.
Check ShippedFileCheck(const std::string& name, const std::string& shipped,
                       const std::string& written, const std::string& refresh);

// All experiments, in the order `semnav-eval --list` prints them.
const std::vector<Experiment>& Experiments();

// Individual experiments.
Result<ExperimentResult> RunSmoke(const EvalContext& ctx);
Result<ExperimentResult> RunSlam(const EvalContext& ctx);
Result<ExperimentResult> RunFollow(const EvalContext& ctx);  // follow [--quick]
Result<ExperimentResult> RunTrainDetectors(const EvalContext& ctx);  // train-detectors
Result<ExperimentResult> RunLegs(const EvalContext& ctx);  // legs [--bag FILE]...
Result<ExperimentResult> RunTrainLegs(const EvalContext& ctx);  // train-legs [--bag FILE]...
Result<ExperimentResult> RunPlanes(const EvalContext& ctx);  // planes FILE.pcd...
Result<ExperimentResult> RunMovingAi(const EvalContext& ctx);  // movingai MAP SCEN...
Result<ExperimentResult> RunPlanner(const EvalContext& ctx);  // planner [--quick]
Result<ExperimentResult> RunPointing(const EvalContext& ctx);  // pointing [--quick]
Result<ExperimentResult> RunTrainPointing(const EvalContext& ctx);  // train-pointing [--quick]
// pointing-population [--quick] [NAME=VALUE]...
Result<ExperimentResult> RunPointingPopulation(const EvalContext& ctx);
Result<ExperimentResult> RunTrainSigns(const EvalContext& ctx);  // train-signs [--quick]
Result<ExperimentResult> RunSigns(const EvalContext& ctx);       // signs [--quick]
Result<ExperimentResult> RunContext(const EvalContext& ctx);     // context [--quick]
// tracking --bag FILE --labels FILE [--scan-topic T] [--odom-topic T] [--min-angle DEG
// --max-angle DEG] [--model FILE]
Result<ExperimentResult> RunTracking(const EvalContext& ctx);

}  // namespace semnav::eval
