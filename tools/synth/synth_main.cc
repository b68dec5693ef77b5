// marrt-synth: renders a synthetic sequence with exact ground truth to a folder
// (layout in tools/synth/sequence_writer.h) for the evaluator, the benchmarks and demos.
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"
#include "server/core/util/field_error.h"
#include "server/core/util/version.h"
#include "tools/synth/scenario.h"
#include "tools/synth/sequence_writer.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::synth {
namespace {

constexpr char kUsage[] = R"(marrt-synth: render a synthetic sequence with exact ground truth.

usage: marrt-synth --out DIR [--scenario S] [--frames N] [--size WxH] [--seed K]
                   [--noise SIGMA] [--blur SIGMA] [--fps F] [--supersample S]
                   [--footage] [--shutter F] [--readout F] [--exposure-swing F]

  --out DIR          output folder (created)
  --scenario S       camera path: orbit | handheld | forward | rotation | drive  (default orbit)
                       orbit     75 degree arc around the scene at ~4 m
                       handheld  small shaky motion around a standing point
                       forward   walking towards the scene
                       rotation  pure pan/tilt about a fixed centre (no translation)
                       drive     a car camera down a street with a 90 degree turn
                                 (buildings, parked cars, open sky; try --size 1241x376 --fps 10)
  --frames N         number of frames                                     (default 120)
  --size WxH         image size in pixels                                 (default 640x480)
  --seed K           scene, texture, trajectory and noise seed            (default 1)
  --noise SIGMA      additive Gaussian pixel noise, grey levels           (default 0)
  --blur SIGMA       Gaussian blur, pixels                                (default 0)
  --shutter F        motion blur: each row exposed for this fraction of the
                     frame interval, 0..1 (default 0)
  --readout F        rolling shutter: the rows read top to bottom over this
                     fraction of the frame interval, 0..1 (default 0)
  --shutter-samples N  renders a frame with --shutter/--readout, odd (default 9;
                     they replace --supersample)
  --exposure-swing F auto-exposure: the gain drifts within 1/(1+F)..1+F (default 0)
  --footage          a phone at 30 fps indoors: --shutter 0.5 --readout 0.7
                     --exposure-swing 0.25 --noise 2 (later flags override)
  --fps F            timestamps are index / F                             (default 30)
  --supersample S    anti-aliasing samples per pixel side, odd            (default 3)
  --help             this text

writes:
  DIR/images/NNNNNN.png   8-bit BGR frames, six digits from 000000
  DIR/depth/NNNNNN.png    16-bit depth in MILLIMETRES along the optical axis (z in the
                          camera frame) at each pixel centre; 0 = no surface
  DIR/groundtruth.tum     TUM lines `t tx ty tz qx qy qz qw`, world_from_cam
                          (world: z up, floor z = 0, metres; camera: x right, y down, z forward)
  DIR/calibration.yaml    OpenCV camera_matrix (pinhole, 60 degree horizontal FOV,
                          cx = W/2, cy = H/2) and zero distortion
exit status: 0 on success, 2 on a bad flag, 1 when rendering or writing fails.
)";

struct Flag {
  const char* name;
  std::function<absl::Status(absl::string_view)> set;
};

absl::Status BadValue(absl::string_view flag, absl::string_view text, absl::string_view expected) {
  return absl::InvalidArgumentError(absl::StrCat(flag, ": expected ", expected, ", got '", text, "'"));
}

std::function<absl::Status(absl::string_view)> IntFlag(const char* flag, int* out) {
  return [=](absl::string_view text) {
    return absl::SimpleAtoi(text, out) ? absl::OkStatus() : BadValue(flag, text, "an integer");
  };
}
std::function<absl::Status(absl::string_view)> DoubleFlag(const char* flag, double* out) {
  return [=](absl::string_view text) {
    return absl::SimpleAtod(text, out) ? absl::OkStatus() : BadValue(flag, text, "a number");
  };
}

// Which flag sets the field a SynthOptions::Check() error names.
std::string FlagForField(const absl::Status& status) {
  const std::string field = ErrorField(status);
  static const std::pair<const char*, const char*> kFields[] = {{"scenario", "--scenario"},
                                                                {"frames", "--frames"},
                                                                {"width", "--size"},
                                                                {"height", "--size"},
                                                                {"noise_sigma", "--noise"},
                                                                {"blur_sigma", "--blur"},
                                                                {"fps", "--fps"},
                                                                {"supersample", "--supersample"},
                                                                {"shutter_exposure", "--shutter"},
                                                                {"shutter_readout", "--readout"},
                                                                {"shutter_samples", "--shutter-samples"},
                                                                {"exposure_swing", "--exposure-swing"}};
  for (const auto& [f, flag] : kFields) {
    if (field == f) return flag;
  }
  return "options";
}

// Parses argv into `options` and `out_dir`; sets `help` for --help.
absl::Status ParseFlags(int argc, char** argv, SynthOptions* options, std::string* out_dir, bool* help) {
  const std::vector<Flag> flags = {
      {"--out",
       [&](absl::string_view v) {
         *out_dir = std::string(v);
         return absl::OkStatus();
       }},
      {"--scenario",
       [&](absl::string_view v) {
         options->scenario = std::string(v);
         return absl::OkStatus();
       }},
      {"--frames", IntFlag("--frames", &options->frames)},
      {"--size",
       [&](absl::string_view v) {
         const std::vector<absl::string_view> wh = absl::StrSplit(v, absl::ByAnyChar("xX"));
         if (wh.size() != 2 || !absl::SimpleAtoi(wh[0], &options->width) ||
             !absl::SimpleAtoi(wh[1], &options->height)) {
           return BadValue("--size", v, "WxH, e.g. 640x480");
         }
         return absl::OkStatus();
       }},
      {"--seed",
       [&](absl::string_view v) {
         return absl::SimpleAtoi(v, &options->seed) ? absl::OkStatus()
                                                    : BadValue("--seed", v, "a non-negative integer");
       }},
      {"--noise", DoubleFlag("--noise", &options->noise_sigma)},
      {"--blur", DoubleFlag("--blur", &options->blur_sigma)},
      {"--fps", DoubleFlag("--fps", &options->fps)},
      {"--supersample", IntFlag("--supersample", &options->supersample)},
      {"--shutter", DoubleFlag("--shutter", &options->shutter.exposure)},
      {"--readout", DoubleFlag("--readout", &options->shutter.readout)},
      {"--shutter-samples", IntFlag("--shutter-samples", &options->shutter.samples)},
      {"--exposure-swing", DoubleFlag("--exposure-swing", &options->exposure_swing)},
  };
  for (int i = 1; i < argc; ++i) {
    absl::string_view arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      *help = true;
      return absl::OkStatus();
    }
    if (arg == "--footage") {
      ApplyFootageDegradations(options);  // flags after it still apply over it
      continue;
    }
    absl::string_view name = arg, value;
    bool has_value = false;
    if (const size_t eq = arg.find('='); eq != absl::string_view::npos) {
      name = arg.substr(0, eq);
      value = arg.substr(eq + 1);
      has_value = true;
    }
    const Flag* flag = nullptr;
    for (const Flag& f : flags) {
      if (name == f.name) flag = &f;
    }
    if (flag == nullptr) return absl::InvalidArgumentError(absl::StrCat("unknown argument '", arg, "' (see --help)"));
    if (!has_value) {
      if (i + 1 >= argc) return absl::InvalidArgumentError(absl::StrCat(name, " needs a value"));
      value = argv[++i];
    }
    if (absl::Status st = flag->set(value); !st.ok()) return st;
  }
  if (out_dir->empty()) return absl::InvalidArgumentError("--out DIR is required");
  if (absl::Status st = options->Check(); !st.ok()) {
    // "frames: must be ..." becomes "--frames: must be ..."; --size names which of the two.
    absl::string_view message = st.message();
    const std::string field = ErrorField(st), flag = FlagForField(st);
    if (flag != "--size") absl::ConsumePrefix(&message, absl::StrCat(field, ": "));
    return absl::InvalidArgumentError(absl::StrCat(flag, ": ", message));
  }
  return absl::OkStatus();
}

int Main(int argc, char** argv) {
  if (marrt::PrintVersionIfAsked(argc, argv, "marrt-synth")) return 0;
  SynthOptions options;
  std::string out_dir;
  bool help = false;
  if (absl::Status st = ParseFlags(argc, argv, &options, &out_dir, &help); !st.ok()) {
    std::fprintf(stderr, "marrt-synth: %s\n", std::string(st.message()).c_str());
    return 2;
  }
  if (help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  auto sequence = SyntheticSequence::Create(options);
  if (!sequence.ok()) {
    std::fprintf(stderr, "marrt-synth: %s\n", std::string(sequence.status().message()).c_str());
    return 1;
  }
  std::fprintf(stderr, "marrt-synth: %s, %d frames %dx%d, seed %llu, renderer '%s' -> %s\n", options.scenario.c_str(),
               options.frames, options.width, options.height, static_cast<unsigned long long>(options.seed),
               (*sequence)->renderer_name().c_str(), out_dir.c_str());
  const auto start = std::chrono::steady_clock::now();
  const absl::Status st = WriteSequence(**sequence, out_dir, [&](int done, int total) {
    if (done % 10 != 0 && done != total) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "marrt-synth: %d/%d frames (%.0f ms/frame)\n", done, total, 1000.0 * s / done);
  });
  if (!st.ok()) {
    std::fprintf(stderr, "marrt-synth: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace marrt::synth

int main(int argc, char** argv) { return marrt::synth::Main(argc, argv); }
