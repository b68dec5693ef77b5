// marrt-server's configuration file (--config FILE, YAML). Top-level keys are the server's flags
// by name (`max-sessions: 8`, dashes or underscores), each a scalar; `session_defaults` holds the
// pipeline options every session starts from unless its open overrides them, written as the
// open's `options` are in the proto's JSON form (`tracker: {max_features: 800}`,
// `estimator: {scheme: ROBUST_SCHEME_BRUMA}`). Unknown keys and bad values are refused naming the
// key; the file is at most 1 MiB. Flags given on the command line override the file.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/pipeline/pipeline_options.h"

namespace marrt {

struct ServerConfigFile {
  // (flag name with underscores, value as text), in file order.
  std::vector<std::pair<std::string, std::string>> flags;
  bool has_session_defaults = false;
  v1::PipelineOptions session_defaults;
};

// Errors name `origin` (the file) and the key ("marrt.yaml: max-sesions: ...").
absl::StatusOr<ServerConfigFile> ParseServerConfig(absl::string_view yaml_text, absl::string_view origin);
absl::StatusOr<ServerConfigFile> LoadServerConfig(const std::string& path);

// `defaults` with the file's session_defaults applied; errors name "session_defaults.<field>".
absl::StatusOr<PipelineOptions> ApplySessionDefaults(const ServerConfigFile& file, PipelineOptions defaults);

// session_defaults as YAML-compatible JSON (for --print-config).
std::string SessionDefaultsText(const v1::PipelineOptions& options);

}  // namespace marrt
