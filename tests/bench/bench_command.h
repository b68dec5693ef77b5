// marrt-bench subcommands register themselves here: each lives in its own file
// (`preemption_bench.cc`, `solvers_bench.cc`, ...) and is picked by name on the command line:
//   marrt-bench <command> [flags...]
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace marrt::bench {

// Runs a subcommand with its arguments (argv[0] is the command name); returns the exit code.
using BenchFunction = std::function<int(int argc, char** argv)>;

struct BenchCommand {
  std::string name;
  std::string summary;
  BenchFunction run;
};

// Registered commands, in registration order.
std::vector<BenchCommand>& BenchCommands();

struct BenchRegistrar {
  BenchRegistrar(std::string name, std::string summary, BenchFunction run) {
    BenchCommands().push_back({std::move(name), std::move(summary), std::move(run)});
  }
};

}  // namespace marrt::bench

// At namespace scope in a subcommand's file:
//   MARRT_BENCH_COMMAND(preemption, "prints the preemption schedule tables", RunPreemption);
#define MARRT_BENCH_COMMAND(name, summary, fn) \
  static const ::marrt::bench::BenchRegistrar marrt_bench_registrar_##name(#name, summary, fn)
