// marrt-server's logs (--log-level debug|info|warning|error, --log-format text|json), on stderr.
// Text is glog's own line. JSON is one object a line: {"ts", "level", "source", "msg"} plus a
// member for every leading `key=value` word of the message, so the session lines
// ("session=s1 camera=cam0 peer=ipv4:… opened …") give "session", "camera" and "peer" fields.
#pragma once

#include <string>

#include "absl/status/status.h"

namespace marrt {

// Call once, after google::InitGoogleLogging. Errors name the flag.
absl::Status SetUpLogging(const std::string& level, const std::string& format);

// The JSON line of one log message (exposed for tests).
std::string JsonLogLine(const char* level, const std::string& timestamp, const std::string& source,
                        const std::string& message);

}  // namespace marrt
