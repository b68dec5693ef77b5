// marrt-bench: whole-stage benchmarks and the thesis' tables. Each subcommand prints its figures
// with a ratio against a baseline run in the same process (these machines are shared and noisy).
#include <cstdio>
#include <cstring>

#include "server/core/util/version.h"
#include "tests/bench/bench_command.h"

namespace marrt::bench {

std::vector<BenchCommand>& BenchCommands() {
  static std::vector<BenchCommand> commands;
  return commands;
}

}  // namespace marrt::bench

int main(int argc, char** argv) {
  if (marrt::PrintVersionIfAsked(argc, argv, "marrt-bench")) return 0;
  const auto& commands = marrt::bench::BenchCommands();
  auto usage = [&](FILE* out) {
    std::fprintf(out, "usage: marrt-bench <command> [flags...]   (marrt-bench <command> --help)\n\ncommands:\n");
    for (const auto& c : commands) std::fprintf(out, "  %-12s %s\n", c.name.c_str(), c.summary.c_str());
  };
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : commands) {
    if (c.name == argv[1]) return c.run(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "marrt-bench: unknown command '%s'\n\n", argv[1]);
  usage(stderr);
  return 2;
}
