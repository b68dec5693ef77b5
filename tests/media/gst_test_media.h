// Test media for the ingest tests (thesis 4.2.1, FraGra): GStreamer pipelines run to their end
// with a bound, scratch folders, and the short video every file-like source test reads — encoded
// at test time with GStreamer itself, so no binary media lives in the repository.
#pragma once

#include <filesystem>
#include <string>

namespace marrt::testing {

// Runs a gst-launch description until EOS, an error or `timeout_s`; "" at EOS, otherwise the
// error message ("timed out" when no end came). GStreamer must be initialised.
std::string RunToEos(const std::string& description, double timeout_s);

// A fresh folder under the system temp dir (empty path when it cannot be made).
std::filesystem::path MakeTempDir();

// The test clip: `frames` SMPTE colour-bar frames of `width` x `height` at 30 frames/s, MJPEG
// (quality 95) in AVI, written to `file`. "" when written, otherwise why not. Bounded (20 s).
std::string EncodeTestClip(const std::filesystem::path& file, int frames = 30, int width = 320, int height = 240);

}  // namespace marrt::testing
