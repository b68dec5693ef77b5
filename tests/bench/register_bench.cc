// marrt-bench register: the time complexity of the Register module (thesis 4.5 / 5.5), one
// section per part, each timed against a baseline in the same process on the same frames.
//
// Section "depth" (DeEst, 4.5.1): see RunDepthSection.
// Section "insert" (Inserter, 4.5.3): per frame, render + composite + JPEG encode of a few
// models (cube, axes, grid, in turn) over rendered room frames with their exact depth maps as
// the real depth (so occlusion is on). Baseline: a plain OpenCV overlay of the same meshes:
// cv::projectPoints of every vertex, cv::fillConvexPoly of every triangle in its first vertex's
// colour (no depth test, no occlusion, no shading), and the same JPEG encode (EncodeJpeg). The
// Inserter also runs with scissor_to_models = false (the whole frame rendered and read back) to
// show what the bounding-box scissor buys.
//
// Frames are rendered before anything is timed (rendering is not part of the figures) and
// reused in turn; the models sit in front of the first camera so that they stay in view. Each
// frame is timed once per variant, interleaved (ours, whole frame, OpenCV, ...). Percentiles by
// nearest rank (tools/eval/tracker_run.h). llvmpipe uses its own threads (LP_NUM_THREADS);
// OpenCV runs with cv::setNumThreads(1), as the JPEG encode does anyway.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "server/core/register/depth_estimator.h"
#include "server/core/register/inserter.h"
#include "server/core/register/jpeg_encoder.h"
#include "server/core/register/mesh.h"
#include "server/core/register/model_view.h"
#include "server/core/util/timing.h"
#include "tests/bench/bench_command.h"
#include "tools/eval/tracker_run.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::bench {
namespace {

constexpr char kUsage[] =
    "usage: marrt-bench register [--sections insert,depth] [--size WxH] [--frames N] [--models M]\n"
    "                            [--rendered R] [--quality Q] [--seed S]\n"
    "\n"
    "Sections (default: all):\n"
    "  insert   Inserter render + composite + JPEG per frame (real depth occlusion on) vs a plain\n"
    "           OpenCV overlay (projectPoints + fillConvexPoly) with the same JPEG encode; also\n"
    "           the Inserter without the bounding-box scissor. Goal: median <= 6 ms at 640x480.\n"
    "  depth    DeEst per keyframe pair (320 wide) vs full-size OpenCV rectify + StereoSGBM, both\n"
    "           judged against the rendered depth. Goal: median <= 15 ms per keyframe.\n"
    "\n"
    "  --size WxH      image size (default 640x480)\n"
    "  --frames N      timed frames per variant (default 200)\n"
    "  --models M      models drawn per frame, cube / axes / grid in turn (default 3)\n"
    "  --rendered R    distinct rendered room frames, reused in turn (default 8)\n"
    "  --quality Q     JPEG quality (default 90)\n"
    "  --seed S        seed of the rendered sequence (default 1)\n"
    "  --help          this text\n"
    "\n"
    "The machines this runs on are shared and noisy: read the ratios (all variants timed in one\n"
    "process on the same frames, interleaved).\n";

constexpr double kGoalMedianMs = 6.0;

struct BenchConfig {
  std::vector<std::string> sections = {"insert", "depth"};
  int width = 640, height = 480;
  int frames = 200;
  int models = 3;
  int rendered = 8;
  int quality = 90;
  uint64_t seed = 1;
};

int Fail(const std::string& message) {
  std::fprintf(stderr, "marrt-bench register: %s\n\n%s", message.c_str(), kUsage);
  return 2;
}

std::string Ms(double v) { return std::isfinite(v) ? absl::StrFormat("%.2f", v) : std::string("-"); }

std::string TimeRow(const std::string& name, const std::vector<double>& ms) {
  const eval::TimeSummary s = eval::Summarize(ms);
  return absl::StrFormat("| %s | %d | %s | %s | %s | %s | %s |\n", name, s.count, Ms(s.median), Ms(s.p90), Ms(s.p99),
                         Ms(s.max), Ms(s.mean));
}

constexpr char kTimeHeader[] =
    "| variant | frames | median ms | p90 ms | p99 ms | max ms | mean ms |\n|---|---:|---:|---:|---:|---:|---:|\n";

// ---------------------------------------------------------------------------------------------
// Section "insert".

struct PlacedModel {
  std::string id;
  Mesh mesh;
  Rigid3d world_from_model;
  double scale = 1.0;
};

// The plain OpenCV overlay: project every vertex, fill every triangle (painter's order = index
// order, no depth test), in the colour of its first vertex.
void OpenCvOverlay(const CameraIntrinsics& k, const std::vector<PlacedModel>& models,
                   const std::vector<std::vector<cv::Point3f>>& scaled_vertices, const Rigid3d& cam_from_world,
                   double near, cv::Mat* bgr) {
  std::vector<cv::Point2f> pixels;
  for (size_t m = 0; m < models.size(); ++m) {
    const Rigid3d cam_from_model = cam_from_world * models[m].world_from_model;
    cv::Mat rvec, tvec;
    cv::Mat r(3, 3, CV_64F);
    const Eigen::Matrix3d rot = cam_from_model.RotationMatrix();
    for (int i = 0; i < 9; ++i) r.at<double>(i / 3, i % 3) = rot(i / 3, i % 3);
    cv::Rodrigues(r, rvec);
    tvec = (cv::Mat_<double>(3, 1) << cam_from_model.translation.x(), cam_from_model.translation.y(),
            cam_from_model.translation.z());
    cv::projectPoints(scaled_vertices[m], rvec, tvec, k.CvK(), cv::noArray(), pixels);
    const Mesh& mesh = models[m].mesh;
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      bool in_front = true;
      cv::Point corners[3];
      for (int c = 0; c < 3; ++c) {
        const uint32_t v = mesh.indices[t + c];
        const cv::Point3f& p = scaled_vertices[m][v];
        in_front = in_front && (cam_from_model * Eigen::Vector3d(p.x, p.y, p.z)).z() > near;
        corners[c] = cv::Point(cvRound(pixels[v].x * 16), cvRound(pixels[v].y * 16));  // 4 fractional bits
      }
      if (!in_front) continue;
      const Eigen::Vector3f& col = mesh.colors[mesh.indices[t]];
      cv::fillConvexPoly(*bgr, corners, 3, cv::Scalar(col.z() * 255, col.y() * 255, col.x() * 255), cv::LINE_8, 4);
    }
  }
}

int RunInsertSection(const BenchConfig& config) {
  synth::SynthOptions so;
  so.width = config.width;
  so.height = config.height;
  so.frames = config.rendered;
  so.seed = config.seed;
  so.supersample = 1;  // the frames are only a backdrop here
  auto sequence = synth::SyntheticSequence::Create(so);
  if (!sequence.ok()) return Fail(absl::StrCat("synthetic sequence: ", sequence.status().message()));
  const CameraIntrinsics k = (*sequence)->intrinsics();
  std::vector<synth::SynthFrame> frames;
  for (int i = 0; i < config.rendered; ++i) {
    auto frame = (*sequence)->Render(i);
    if (!frame.ok()) return Fail(absl::StrCat("render: ", frame.status().message()));
    frames.push_back(std::move(*frame));
  }

  // Models in front of the first camera, at 60 % of the scene depth there, spread across the view.
  const double scene_z = cv::mean(frames[0].depth_m)[0];
  const double z = 0.6 * scene_z, size = 0.25 * z;
  std::vector<PlacedModel> models;
  for (int m = 0; m < config.models; ++m) {
    const double across = config.models == 1 ? 0.0 : (2.0 * m / (config.models - 1) - 1.0);  // -1 .. 1
    const Eigen::Vector3d in_cam(across * 0.35 * z, 0.1 * z * ((m % 2) ? 1 : -1), z);
    const Rigid3d cam_from_model(Eigen::Quaterniond(Eigen::AngleAxisd(0.5 + m, Eigen::Vector3d(1, 1, 0).normalized())),
                                 in_cam);
    PlacedModel pm;
    pm.id = absl::StrCat("model", m);
    pm.mesh = m % 3 == 0 ? MakeCube(1.0) : m % 3 == 1 ? MakeAxes(1.0) : MakeGrid(1.0, 8);
    pm.world_from_model = frames[0].world_from_cam * cam_from_model;
    pm.scale = size;
    models.push_back(std::move(pm));
  }
  std::vector<std::vector<cv::Point3f>> scaled_vertices(models.size());
  size_t triangles = 0;
  for (size_t m = 0; m < models.size(); ++m) {
    for (const Eigen::Vector3f& p : models[m].mesh.positions) {
      const Eigen::Vector3f s = p * static_cast<float>(models[m].scale);
      scaled_vertices[m].emplace_back(s.x(), s.y(), s.z());
    }
    triangles += models[m].mesh.TriangleCount();
  }

  InserterOptions options;
  options.jpeg_quality = config.quality;
  InserterOptions whole_options = options;
  whole_options.scissor_to_models = false;
  auto ours = Inserter::Create(k, options);
  auto whole = Inserter::Create(k, whole_options);
  if (!ours.ok()) return Fail(absl::StrCat("inserter: ", ours.status().message()));
  if (!whole.ok()) return Fail(absl::StrCat("inserter: ", whole.status().message()));
  for (const PlacedModel& pm : models) {
    for (Inserter* in : {ours->get(), whole->get()}) {
      if (absl::Status st = in->AddModel(pm.id, pm.mesh); !st.ok()) return Fail(std::string(st.message()));
    }
  }

  constexpr double kNear = 0.05, kFar = 50.0;
  cv::setNumThreads(1);
  std::vector<double> ours_ms, whole_ms, cv_ms, upload_ms, render_ms, blend_ms, encode_ms, region_fraction;
  std::vector<double> ours_kb, cv_kb;
  int models_drawn = 0;
  for (int i = 0; i < config.frames; ++i) {
    const synth::SynthFrame& f = frames[i % frames.size()];
    const Rigid3d cam_from_world = f.world_from_cam.Inverse();
    std::vector<ModelDraw> draws;
    for (const PlacedModel& pm : models)
      draws.push_back({pm.id, GlModelView(cam_from_world, pm.world_from_model, pm.scale)});

    InsertReport report;
    Stopwatch a;
    auto jpeg = (*ours)->CompositeJpeg(f.image, f.depth_m, draws, kNear, kFar, &report);
    ours_ms.push_back(a.ElapsedMicros() / 1000.0);
    if (!jpeg.ok()) return Fail(absl::StrCat("composite: ", jpeg.status().message()));
    upload_ms.push_back(report.upload_micros / 1000.0);
    render_ms.push_back(report.render_micros / 1000.0);
    blend_ms.push_back(report.blend_micros / 1000.0);
    encode_ms.push_back(report.encode_micros / 1000.0);
    region_fraction.push_back(double(report.region.area()) / (k.width * k.height));
    ours_kb.push_back(jpeg->size() / 1024.0);
    models_drawn += report.models_drawn;

    Stopwatch b;
    auto whole_jpeg = (*whole)->CompositeJpeg(f.image, f.depth_m, draws, kNear, kFar);
    whole_ms.push_back(b.ElapsedMicros() / 1000.0);
    if (!whole_jpeg.ok()) return Fail(absl::StrCat("composite: ", whole_jpeg.status().message()));

    Stopwatch c;
    cv::Mat overlay = f.image.clone();
    OpenCvOverlay(k, models, scaled_vertices, cam_from_world, kNear, &overlay);
    auto cv_jpeg = EncodeJpeg(overlay, config.quality);
    cv_ms.push_back(c.ElapsedMicros() / 1000.0);
    if (!cv_jpeg.ok()) return Fail(std::string(cv_jpeg.status().message()));
    cv_kb.push_back(cv_jpeg->size() / 1024.0);
  }

  const eval::TimeSummary o = eval::Summarize(ours_ms), w = eval::Summarize(whole_ms), c = eval::Summarize(cv_ms);
  std::printf("## insert: Inserter render + composite + JPEG vs OpenCV overlay + JPEG\n\n");
  std::printf("renderer: %s\n", (*ours)->RendererName().c_str());
  std::printf(
      "frames: %d x %d, %d timed per variant over %d rendered room frames; %zu models (%zu triangles), "
      "%.2f drawn per frame on average; JPEG quality %d; real depth occlusion on\n\n",
      k.width, k.height, config.frames, config.rendered, models.size(), triangles, double(models_drawn) / config.frames,
      config.quality);
  std::string table = kTimeHeader;
  absl::StrAppend(&table, TimeRow("Inserter (scissored to the models)", ours_ms),
                  TimeRow("Inserter, whole frame", whole_ms),
                  TimeRow("OpenCV overlay (projectPoints + fillConvexPoly)", cv_ms));
  absl::StrAppend(&table,
                  absl::StrFormat("| ratio Inserter / OpenCV | | %s | %s | %s | %s | %s |\n", Ms(o.median / c.median),
                                  Ms(o.p90 / c.p90), Ms(o.p99 / c.p99), Ms(o.max / c.max), Ms(o.mean / c.mean)));
  absl::StrAppend(
      &table, absl::StrFormat("| ratio whole frame / scissored | | %s | %s | %s | %s | %s |\n", Ms(w.median / o.median),
                              Ms(w.p90 / o.p90), Ms(w.p99 / o.p99), Ms(w.max / o.max), Ms(w.mean / o.mean)));
  std::printf("%s\n", table.c_str());
  std::string stages = "| Inserter stage | median ms | p99 ms |\n|---|---:|---:|\n";
  for (const auto& [name, ms] :
       std::vector<std::pair<std::string, const std::vector<double>*>>{{"upload real depth (region)", &upload_ms},
                                                                       {"render + read back (region)", &render_ms},
                                                                       {"frame copy + blend", &blend_ms},
                                                                       {"JPEG encode", &encode_ms}}) {
    const eval::TimeSummary s = eval::Summarize(*ms);
    absl::StrAppend(&stages, absl::StrFormat("| %s | %s | %s |\n", name, Ms(s.median), Ms(s.p99)));
  }
  std::printf("%s\n", stages.c_str());
  std::printf("rendered region: median %.1f %% of the frame; JPEG median %.1f KiB (Inserter), %.1f KiB (OpenCV)\n",
              100.0 * eval::Summarize(region_fraction).median, eval::Summarize(ours_kb).median,
              eval::Summarize(cv_kb).median);
  std::printf("goal: Inserter median <= %.0f ms per frame: %s (%.2f ms)\n\n", kGoalMedianMs,
              o.median <= kGoalMedianMs ? "met" : "NOT met", o.median);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Section "depth" (DeEst, 4.5.1): per keyframe pair of the rendered orbit, DeEst at its working
// size (320 wide) against the baseline of full-size OpenCV: stereoRectify + remap + StereoSGBM on
// the 640x480 pair with the disparity range scaled to match, same block and penalties; accuracy
// of both against the rendered depth (median relative error over pixels with a depth).

double MedianRelativeError(const cv::Mat& depth, const cv::Mat& truth_full, double* valid) {
  cv::Mat truth;
  cv::resize(truth_full, truth, depth.size(), 0, 0, cv::INTER_NEAREST);
  std::vector<double> errors;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth.at<float>(y, x), t = truth.at<float>(y, x);
      if (z > 0.0f && t > 0.0f) errors.push_back(std::abs(z - t) / t);
    }
  }
  *valid = static_cast<double>(errors.size()) / depth.total();
  if (errors.empty()) return NAN;
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  return errors[errors.size() / 2];
}

// Full-size OpenCV: rectify, SGBM with the disparity range of DeEst scaled to the full width,
// depth Z = f B / d in the rectified key view (no map back: the baseline's timing only needs
// the matcher's work; accuracy is judged in the rectified view, which is within the rotation of
// a few degrees of the key view).
cv::Mat OpenCvFullSgbm(const cv::Mat& key, const cv::Mat& other, const Rigid3d& other_from_key,
                       const CameraIntrinsics& k, int disparities) {
  const Eigen::Matrix3d r = other_from_key.RotationMatrix();
  cv::Mat rm(3, 3, CV_64F), t = (cv::Mat_<double>(3, 1) << other_from_key.translation.x(),
                                 other_from_key.translation.y(), other_from_key.translation.z());
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rm.at<double>(i, j) = r(i, j);
  }
  cv::Mat r1, r2, p1, p2, q, m1x, m1y, m2x, m2y, a, b, d16;
  const cv::Size size(k.width, k.height);
  cv::stereoRectify(cv::Mat(k.CvK()), k.CvDistortion(), cv::Mat(k.CvK()), k.CvDistortion(), size, rm, t, r1, r2, p1, p2,
                    q, cv::CALIB_ZERO_DISPARITY, 1.0, size);
  cv::initUndistortRectifyMap(cv::Mat(k.CvK()), k.CvDistortion(), r1, p1, size, CV_32FC1, m1x, m1y);
  cv::initUndistortRectifyMap(cv::Mat(k.CvK()), k.CvDistortion(), r2, p2, size, CV_32FC1, m2x, m2y);
  cv::remap(key, a, m1x, m1y, cv::INTER_LINEAR);
  cv::remap(other, b, m2x, m2y, cv::INTER_LINEAR);
  const bool flip = p2.at<double>(0, 3) > 0.0;
  if (flip) {
    cv::flip(a, a, 1);
    cv::flip(b, b, 1);
  }
  const int block = 5;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, disparities, block, 8 * block * block, 32 * block * block, 1,
                                                        0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  sgbm->compute(a, b, d16);
  if (flip) cv::flip(d16, d16, 1);
  const double fb = std::abs(p2.at<double>(0, 3));
  cv::Mat depth(d16.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < d16.rows; ++y) {
    for (int x = 0; x < d16.cols; ++x) {
      const int16_t d = d16.at<int16_t>(y, x);
      if (d > 16) depth.at<float>(y, x) = static_cast<float>(16.0 * fb / d);
    }
  }
  return depth;
}

int RunDepthSection(const BenchConfig& config) {
  synth::SynthOptions so;
  so.width = config.width;
  so.height = config.height;
  so.frames = 120;
  so.seed = config.seed;
  auto sequence = synth::SyntheticSequence::Create(so);
  if (!sequence.ok()) return Fail(absl::StrCat("synthetic sequence: ", sequence.status().message()));
  const CameraIntrinsics k = (*sequence)->intrinsics();
  // Pairs three frames apart along the orbit (~13 cm, the baseline DepthMapper picks there).
  struct Pair {
    cv::Mat key, other, truth;
    Rigid3d other_from_key;
  };
  std::vector<Pair> pairs;
  const int count = std::min(config.rendered, 16);
  for (int p = 0; p < count; ++p) {
    const int i = 10 + 6 * p;
    auto a = (*sequence)->Render(i), b = (*sequence)->Render(i - 3);
    if (!a.ok() || !b.ok()) return Fail("render failed");
    Pair pair;
    cv::cvtColor(a->image, pair.key, cv::COLOR_BGR2GRAY);
    cv::cvtColor(b->image, pair.other, cv::COLOR_BGR2GRAY);
    pair.truth = a->depth_m;
    pair.other_from_key = b->world_from_cam.Inverse() * a->world_from_cam;
    pairs.push_back(std::move(pair));
  }
  const DepthEstimator estimator;
  const int full_disparities =
      16 *
      ((estimator.options().num_disparities * config.width / std::max(1, estimator.options().working_width) + 15) / 16);
  std::vector<double> ours_ms, cv_ms, ours_err, cv_err, ours_valid, cv_valid;
  std::map<std::string, std::vector<double>> stages;
  const int rounds = std::max(1, config.frames / static_cast<int>(pairs.size()) / 4);
  for (int round = 0; round < rounds; ++round) {
    for (const Pair& pair : pairs) {
      Stopwatch w1;
      absl::StatusOr<KeyframeDepth> ours = estimator.Estimate(pair.key, pair.other, pair.other_from_key, k);
      ours_ms.push_back(w1.ElapsedSeconds() * 1e3);
      if (!ours.ok()) return Fail(absl::StrCat("DeEst: ", ours.status().message()));
      for (const StageTiming& t : ours->timings.entries()) stages[t.stage].push_back(t.micros / 1e3);
      Stopwatch w2;
      const cv::Mat full = OpenCvFullSgbm(pair.key, pair.other, pair.other_from_key, k, full_disparities);
      cv_ms.push_back(w2.ElapsedSeconds() * 1e3);
      if (round == 0) {
        double valid = 0.0;
        ours_err.push_back(100.0 * MedianRelativeError(ours->depth, pair.truth, &valid));
        ours_valid.push_back(100.0 * valid);
        cv_err.push_back(100.0 * MedianRelativeError(full, pair.truth, &valid));
        cv_valid.push_back(100.0 * valid);
      }
    }
  }
  const eval::TimeSummary o = eval::Summarize(ours_ms), c = eval::Summarize(cv_ms);
  std::printf(
      "## depth: DeEst per keyframe pair, %dx%d frames, working width %d, %d disparities (%zu pairs x %d rounds)\n\n",
      config.width, config.height, estimator.options().working_width, estimator.options().num_disparities, pairs.size(),
      rounds);
  std::printf("%s", kTimeHeader);
  std::printf("%s", TimeRow("DeEst (320 wide, rectify + SGBM + back into the key view)", ours_ms).c_str());
  std::printf(
      "%s",
      TimeRow(absl::StrFormat("OpenCV full-size rectify + SGBM (%d disparities)", full_disparities), cv_ms).c_str());
  std::printf("\nDeEst stages (median ms):");
  for (const auto& [stage, ms] : stages) std::printf(" %s %.2f", stage.c_str(), eval::Summarize(ms).median);
  std::printf("\nratio DeEst / OpenCV full size: %.2f (median)\n", o.median / c.median);
  std::printf(
      "accuracy vs rendered depth (median over pairs): DeEst %.2f %% error, %.1f %% valid; OpenCV full size "
      "%.2f %% error, %.1f %% valid (in its rectified view)\n",
      eval::Summarize(ours_err).median, eval::Summarize(ours_valid).median, eval::Summarize(cv_err).median,
      eval::Summarize(cv_valid).median);
  std::printf("goal: DeEst median <= 15 ms per keyframe at 320x240: %s (%.2f ms)\n\n",
              o.median <= 15.0 ? "met" : "NOT met", o.median);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The sections, in the order they run.

struct Section {
  const char* name;
  int (*run)(const BenchConfig&);
};
constexpr Section kSections[] = {{"insert", RunInsertSection}, {"depth", RunDepthSection}};

int RunRegisterBench(int argc, char** argv) {
  BenchConfig config;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i], value;
    const size_t eq = flag.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (!inline_value) {
      if (i + 1 >= argc) return Fail(absl::StrCat(flag, ": expected a value"));
      value = argv[++i];
    }
    auto positive = [&](int* out) { return absl::SimpleAtoi(value, out) && *out >= 1; };
    if (flag == "--sections") {
      config.sections = absl::StrSplit(value, ',', absl::SkipEmpty());
    } else if (flag == "--size") {
      const std::vector<std::string> wh = absl::StrSplit(value, 'x');
      if (wh.size() != 2 || !absl::SimpleAtoi(wh[0], &config.width) || !absl::SimpleAtoi(wh[1], &config.height)) {
        return Fail(absl::StrCat("--size: expected WxH, e.g. 640x480, got '", value, "'"));
      }
    } else if (flag == "--frames") {
      if (!positive(&config.frames)) return Fail(absl::StrCat("--frames: expected an integer >= 1, got '", value, "'"));
    } else if (flag == "--models") {
      if (!positive(&config.models)) return Fail(absl::StrCat("--models: expected an integer >= 1, got '", value, "'"));
    } else if (flag == "--rendered") {
      if (!positive(&config.rendered))
        return Fail(absl::StrCat("--rendered: expected an integer >= 1, got '", value, "'"));
    } else if (flag == "--quality") {
      if (!positive(&config.quality) || config.quality > 100) {
        return Fail(absl::StrCat("--quality: expected an integer in [1, 100], got '", value, "'"));
      }
    } else if (flag == "--seed") {
      if (!absl::SimpleAtoi(value, &config.seed))
        return Fail(absl::StrCat("--seed: expected an unsigned integer, got '", value, "'"));
    } else {
      return Fail(absl::StrCat("unknown flag '", flag, "'"));
    }
  }
  for (const std::string& name : config.sections) {
    const Section* section = nullptr;
    for (const Section& s : kSections) {
      if (name == s.name) section = &s;
    }
    if (section == nullptr) return Fail(absl::StrCat("--sections: unknown section '", name, "'"));
    if (int rc = section->run(config); rc != 0) return rc;
  }
  return 0;
}

}  // namespace

MARRT_BENCH_COMMAND(register, "Register: Inserter render + composite + JPEG vs an OpenCV overlay", RunRegisterBench);

}  // namespace marrt::bench
