// libFuzzer target: the server's configuration file (--config YAML, with session_defaults
// through the open's own validation) and its token list (--auth-tokens). Operator input rather
// than a remote caller's, but parsed by the same server: it must never crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/service/auth_tokens.h"
#include "server/service/server_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (auto file = marrt::ParseServerConfig(text, "fuzz.yaml"); file.ok()) {
    (void)marrt::ApplySessionDefaults(*file, marrt::PipelineOptions{});
  }
  if (auto tokens = marrt::TokenTable::Parse(text, "tokens"); tokens.ok()) {
    (void)tokens->Authenticate("Bearer " + text.substr(0, 64));
  }
  return 0;
}
