// Lets command lines spell flags with dashes (`--max-sessions 4`), as the README does, while
// absl flags are declared with underscores: rewrites `--a-b[=v]` to `--a_b[=v]` before parsing.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

namespace marrt {

class DashedFlags {
 public:
  DashedFlags(int argc, char** argv) {
    storage_.reserve(argc);
    for (int i = 0; i < argc; ++i) {
      std::string arg = argv[i];
      if (i > 0 && arg.size() > 2 && arg[0] == '-' && arg[1] == '-') {
        const size_t end = std::min(arg.find('='), arg.size());
        for (size_t k = 2; k < end; ++k) {
          if (arg[k] == '-') arg[k] = '_';
        }
      }
      storage_.push_back(std::move(arg));
    }
    for (std::string& s : storage_) pointers_.push_back(s.data());
    pointers_.push_back(nullptr);
  }
  int argc() const { return static_cast<int>(storage_.size()); }
  char** argv() { return pointers_.data(); }

 private:
  std::vector<std::string> storage_;
  std::vector<char*> pointers_;
};

}  // namespace marrt
