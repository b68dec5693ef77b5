#include "server/service/server_config.h"

#include <exception>

#include <google/protobuf/util/json_util.h>
#include <yaml-cpp/yaml.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/strip.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/service/session_config_proto.h"

namespace marrt {
namespace {

constexpr size_t kMaxConfigBytes = 1 << 20;
constexpr int kMaxDepth = 8;

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      absl::StrAppend(&out, "\\u00", absl::Hex(static_cast<unsigned char>(c), absl::kZeroPad2));
      continue;
    }
    out += c;
  }
  return out + "\"";
}

// A YAML node as JSON text for protobuf's JSON parser: scalars that read as numbers or booleans
// go unquoted, everything else as strings.
absl::StatusOr<std::string> ToJson(const YAML::Node& node, const std::string& key, int depth) {
  if (depth > kMaxDepth) return absl::InvalidArgumentError(absl::StrCat(key, ": nested too deeply"));
  switch (node.Type()) {
    case YAML::NodeType::Map: {
      std::string out = "{";
      bool first = true;
      for (const auto& item : node) {
        if (!item.first.IsScalar()) return absl::InvalidArgumentError(absl::StrCat(key, ": a key is not a plain name"));
        const std::string name = item.first.Scalar();
        MARRT_ASSIGN_OR_RETURN(const std::string value, ToJson(item.second, absl::StrCat(key, ".", name), depth + 1));
        absl::StrAppend(&out, first ? "" : ",", Quoted(name), ":", value);
        first = false;
      }
      return out + "}";
    }
    case YAML::NodeType::Sequence: {
      std::string out = "[";
      for (size_t i = 0; i < node.size(); ++i) {
        MARRT_ASSIGN_OR_RETURN(const std::string value, ToJson(node[i], absl::StrCat(key, "[", i, "]"), depth + 1));
        absl::StrAppend(&out, i ? "," : "", value);
      }
      return out + "]";
    }
    case YAML::NodeType::Scalar: {
      const std::string& text = node.Scalar();
      double number = 0.0;
      if (text == "true" || text == "false" || absl::SimpleAtod(text, &number)) return text;
      return Quoted(text);
    }
    default: return std::string("null");
  }
}

absl::StatusOr<ServerConfigFile> ParseServerConfigNodes(absl::string_view yaml_text, absl::string_view origin);

}  // namespace

absl::StatusOr<ServerConfigFile> ParseServerConfig(absl::string_view yaml_text, absl::string_view origin) {
  // yaml-cpp reports a node of the wrong kind by throwing; every such case is a bad file.
  try {
    return ParseServerConfigNodes(yaml_text, origin);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(origin, ": ", e.what()));
  }
}

namespace {

absl::StatusOr<ServerConfigFile> ParseServerConfigNodes(absl::string_view yaml_text, absl::string_view origin) {
  if (yaml_text.size() > kMaxConfigBytes) {
    return absl::InvalidArgumentError(absl::StrCat(origin, ": larger than ", kMaxConfigBytes, " bytes"));
  }
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(origin, ": not YAML: ", e.what()));
  }
  ServerConfigFile file;
  if (root.IsNull()) return file;
  if (!root.IsMap())
    return absl::InvalidArgumentError(absl::StrCat(origin, ": the top level must be a mapping of keys"));
  for (const auto& item : root) {
    if (!item.first.IsScalar()) return absl::InvalidArgumentError(absl::StrCat(origin, ": a key is not a plain name"));
    const std::string key = item.first.Scalar();
    if (key == "session_defaults" || key == "session-defaults") {
      if (!item.second.IsMap())
        return absl::InvalidArgumentError(absl::StrCat(origin, ": ", key, ": must be a mapping"));
      MARRT_ASSIGN_OR_RETURN(const std::string json, ToJson(item.second, key, 0));
      google::protobuf::util::JsonParseOptions options;
      options.ignore_unknown_fields = false;
      const auto parsed = google::protobuf::util::JsonStringToMessage(json, &file.session_defaults, options);
      if (!parsed.ok()) {
        return absl::InvalidArgumentError(absl::StrCat(origin, ": session_defaults: ", parsed.message().as_string()));
      }
      file.has_session_defaults = true;
      continue;
    }
    if (!item.second.IsScalar()) {
      return absl::InvalidArgumentError(absl::StrCat(origin, ": ", key, ": must be a single value"));
    }
    file.flags.emplace_back(absl::StrReplaceAll(key, {{"-", "_"}}), item.second.Scalar());
  }
  return file;
}

}  // namespace

absl::StatusOr<ServerConfigFile> LoadServerConfig(const std::string& path) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, ReadBoundedFile(path, kMaxConfigBytes, "--config"));
  return ParseServerConfig(text, path);
}

absl::StatusOr<PipelineOptions> ApplySessionDefaults(const ServerConfigFile& file, PipelineOptions defaults) {
  if (!file.has_session_defaults) return defaults;
  if (file.session_defaults.has_depth()) {
    return UnimplementedField("session_defaults.depth", "is not configurable per server yet (give it in the open)");
  }
  absl::Status status = ApplyPipelineOptions(file.session_defaults, &defaults);
  if (status.ok()) status = PrefixField(defaults.Check(), "open.options");
  if (status.ok()) return defaults;
  // The open's field names, rooted where the file has them.
  std::string field = ErrorField(status);
  absl::string_view message = status.message();
  absl::ConsumePrefix(&message, absl::StrCat(field, ": "));
  if (absl::StartsWith(field, "open.options")) field = absl::StrCat("session_defaults", field.substr(12));
  return FieldError(status.code(), field, message);
}

std::string SessionDefaultsText(const v1::PipelineOptions& options) {
  std::string json;
  google::protobuf::util::JsonPrintOptions print;
  print.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(options, &json, print);
  return json;
}

}  // namespace marrt
