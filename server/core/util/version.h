// The version every binary prints for --version: the CMake project version and the git revision
// the build was configured from ("unknown" outside a git checkout). Defined in a file CMake
// generates (cmake/version.cc.in), so a new revision rebuilds only that file.
#pragma once

#include <cstdio>
#include <cstring>
#include <string>

namespace marrt {

const char* ProjectVersion();
const char* GitRevision();
// "marrt-server 0.1.0 (git 1a2b3c4)".
std::string VersionString(const std::string& program);

// For binaries with their own argument parsing: prints the version and returns true when the
// only argument is --version.
inline bool PrintVersionIfAsked(int argc, char** argv, const std::string& program) {
  if (argc != 2 || std::strcmp(argv[1], "--version") != 0) return false;
  std::printf("%s\n", VersionString(program).c_str());
  return true;
}

}  // namespace marrt
