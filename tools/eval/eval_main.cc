// marrt-eval: trajectory accuracy of an estimated camera path against ground truth, printed as
// one JSON object on stdout (see tools/eval/trajectory_metrics.h for the fields).
//
//   marrt-eval ate --gt FILE --gt-format tum|kitti --est FILE [--est-format tum|kitti]
//                  [--fps F] [--max-dt S] [--rpe-delta N]
//
// Exit status: 0 with a report (also for an empty estimate, whose report says so), 1 when a file
// cannot be read or evaluated, 2 for a bad command line.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "server/core/util/trajectory_io.h"
#include "server/core/util/version.h"
#include "tools/eval/trajectory_metrics.h"

namespace {

constexpr int kExitError = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage = R"(usage: marrt-eval ate --gt FILE --gt-format tum|kitti --est FILE [options]

Compares an estimated camera trajectory with ground truth and prints one JSON object:
frames, matched, tracked_fraction, ATE (RMSE/median/max of camera centres) after Sim(3) and
SE(3) alignment, the Sim(3) scale, path length, ATE in % of the path, RPE (translation after
the Sim(3) scale, rotation in degrees) and a note when something could not be computed.

  --gt FILE             ground-truth trajectory (world_from_cam)
  --gt-format FORMAT    tum (t tx ty tz qx qy qz qw) or kitti (12 numbers a line, no time)
  --est FILE            estimated trajectory (world_from_cam)
  --est-format FORMAT   tum or kitti (default tum)
  --fps F               frame rate giving KITTI line i the timestamp i/F (default 30)
  --max-dt S            association tolerance in seconds (default 0.01)
  --rpe-delta N         RPE frame step (default 1)
  --help                this text
)";

struct Args {
  std::string gt, gt_format, est, est_format = "tum";
  double fps = 30.0;
  marrt::eval::TrajectoryEvalOptions eval;
};

int UsageError(const std::string& message) {
  std::cerr << "marrt-eval: " << message << "\n(run `marrt-eval --help` for usage)\n";
  return kExitUsage;
}

// Returns the exit code on a bad command line, -1 when `args` is complete.
int ParseAteArgs(const std::vector<std::string>& argv, Args* args) {
  const std::vector<std::string> known = {"--gt",  "--gt-format", "--est",      "--est-format",
                                          "--fps", "--max-dt",    "--rpe-delta"};
  std::map<std::string, std::string> values;
  for (size_t i = 0; i < argv.size(); ++i) {
    std::string flag = argv[i], value;
    bool has_value = false;
    if (const size_t eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    if (std::find(known.begin(), known.end(), flag) == known.end()) {
      return UsageError(flag.rfind("--", 0) == 0 ? absl::StrCat("unknown flag ", flag)
                                                 : absl::StrCat("unexpected argument '", flag, "'"));
    }
    if (!has_value) {
      if (i + 1 >= argv.size()) return UsageError(absl::StrCat(flag, " needs a value"));
      value = argv[++i];
    }
    values[flag] = value;
  }
  for (const char* required : {"--gt", "--gt-format", "--est"}) {
    if (!values.count(required) || values[required].empty()) return UsageError(absl::StrCat(required, " is required"));
  }
  args->gt = values["--gt"];
  args->gt_format = values["--gt-format"];
  args->est = values["--est"];
  if (values.count("--est-format")) args->est_format = values["--est-format"];
  for (const char* flag : {"--gt-format", "--est-format"}) {
    const std::string& format = flag == std::string_view("--gt-format") ? args->gt_format : args->est_format;
    if (format != "tum" && format != "kitti") {
      return UsageError(absl::StrCat(flag, " must be tum or kitti, got '", format, "'"));
    }
  }
  if (values.count("--fps") &&
      (!absl::SimpleAtod(values["--fps"], &args->fps) || !std::isfinite(args->fps) || args->fps <= 0.0)) {
    return UsageError(absl::StrCat("--fps must be a positive number, got '", values["--fps"], "'"));
  }
  if (values.count("--max-dt") && (!absl::SimpleAtod(values["--max-dt"], &args->eval.max_time_diff_s) ||
                                   !std::isfinite(args->eval.max_time_diff_s) || args->eval.max_time_diff_s < 0.0)) {
    return UsageError(
        absl::StrCat("--max-dt must be a non-negative number of seconds, got '", values["--max-dt"], "'"));
  }
  if (values.count("--rpe-delta") &&
      (!absl::SimpleAtoi(values["--rpe-delta"], &args->eval.rpe_delta) || args->eval.rpe_delta < 1)) {
    return UsageError(absl::StrCat("--rpe-delta must be an integer >= 1, got '", values["--rpe-delta"], "'"));
  }
  if (absl::Status st = args->eval.Check(); !st.ok()) return UsageError(std::string(st.message()));
  return -1;
}

absl::StatusOr<marrt::Trajectory> ReadTrajectory(const std::string& path, const std::string& format, double fps) {
  return format == "kitti" ? marrt::ReadKittiTrajectory(path, fps) : marrt::ReadTumTrajectory(path);
}

int RunAte(const std::vector<std::string>& argv) {
  Args args;
  if (const int rc = ParseAteArgs(argv, &args); rc >= 0) return rc;
  absl::StatusOr<marrt::Trajectory> gt = ReadTrajectory(args.gt, args.gt_format, args.fps);
  if (!gt.ok()) {
    std::cerr << "marrt-eval: --gt: " << gt.status().message() << "\n";
    return kExitError;
  }
  absl::StatusOr<marrt::Trajectory> est = ReadTrajectory(args.est, args.est_format, args.fps);
  if (!est.ok()) {
    std::cerr << "marrt-eval: --est: " << est.status().message() << "\n";
    return kExitError;
  }
  absl::StatusOr<marrt::eval::TrajectoryReport> report = marrt::eval::EvaluateTrajectory(*gt, *est, args.eval);
  if (!report.ok()) {
    std::cerr << "marrt-eval: evaluating '" << args.est << "' against '" << args.gt
              << "': " << report.status().message() << "\n";
    return kExitError;
  }
  std::cout << marrt::eval::ToJson(*report) << std::endl;
  if (!report->note.empty()) std::cerr << "marrt-eval: note: " << report->note << "\n";
  return EXIT_SUCCESS;
}

}  // namespace

int main(int argc, char** argv) {
  if (marrt::PrintVersionIfAsked(argc, argv, "marrt-eval")) return 0;
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) return UsageError("missing command (ate)");
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help" ||
      std::find(args.begin(), args.end(), "--help") != args.end()) {
    std::cout << kUsage;
    return EXIT_SUCCESS;
  }
  if (args[0] != "ate") return UsageError(absl::StrCat("unknown command '", args[0], "' (expected ate)"));
  return RunAte(std::vector<std::string>(args.begin() + 1, args.end()));
}
