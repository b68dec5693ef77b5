#include "server/core/util/bounded_file.h"

#include <fstream>

#include "absl/strings/str_cat.h"

namespace marrt {

absl::StatusOr<std::string> ReadBoundedFile(const std::string& path, size_t max_bytes, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(what, ": cannot read '", path, "'"));
  std::string text(max_bytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  if (text.size() > max_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": '", path, "' is larger than ", max_bytes, " bytes"));
  }
  return text;
}

}  // namespace marrt
