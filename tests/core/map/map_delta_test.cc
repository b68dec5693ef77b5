// outputs.map's deltas (map_delta.h): the first update holds the whole map, later ones only what
// changed (new, moved, re-observed, removed), colours come from the frame where the pose projects
// each point, the per-update cap carries the rest over, and a client applying every delta ends
// with exactly the map.
#include "server/core/map/map_delta.h"

#include <map>

#include <gtest/gtest.h>

namespace marrt {
namespace {

CameraIntrinsics Camera() {
  CameraIntrinsics c;
  c.width = 64;
  c.height = 48;
  c.fx = c.fy = 50.0;
  c.cx = 31.5;
  c.cy = 23.5;
  return c;
}

Keyframe Observing(std::vector<uint64_t> ids) {
  Keyframe k;
  k.pixels.assign(ids.size(), cv::Point2f(0, 0));
  k.xy.assign(ids.size(), Eigen::Vector2d::Zero());
  k.descriptors = cv::Mat::zeros(static_cast<int>(ids.size()), 32, CV_8U);
  k.point_ids = std::move(ids);
  return k;
}

// A client's copy: every delta applied in order.
struct ClientCopy {
  std::map<uint64_t, MapPointUpdate> points;
  std::map<uint64_t, Rigid3d> keyframes;
  void Apply(const MapDelta& d) {
    for (uint64_t id : d.removed_points) points.erase(id);
    for (uint64_t id : d.removed_keyframes) keyframes.erase(id);
    for (const MapPointUpdate& p : d.points) points[p.id] = p;
    for (const MapKeyframeUpdate& k : d.keyframes) keyframes[k.id] = k.world_from_cam;
  }
};

TEST(MapDelta, SendsTheMapOnceThenOnlyWhatChanged) {
  Map map(4);
  const uint64_t a = map.AddPoint({0, 0, 2}), b = map.AddPoint({1, 0, 2}), c = map.AddPoint({100, 0, 2});
  map.AddKeyframe(Observing({a, b}), {a, b, c});
  MapDeltaBuilder builder(MapDeltaOptions{});
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));  // B, G, R
  bgr.at<cv::Vec3b>(24, 32) = cv::Vec3b(1, 2, 3);        // where a projects (u 31.5 -> 32)
  const std::optional<Rigid3d> at_origin = Rigid3d();
  ClientCopy client;

  MapDelta first = builder.Update(map, Camera(), at_origin, bgr, cv::Mat());
  ASSERT_EQ(first.points.size(), 3u);
  ASSERT_EQ(first.keyframes.size(), 1u);
  EXPECT_EQ(first.points[0].id, a);
  EXPECT_EQ(first.points[0].rgb, 0x030201u);  // its pixel's colour
  EXPECT_EQ(first.points[0].observations, 1);
  EXPECT_EQ(first.points[1].rgb, 0x1e140au);  // b: the frame's colour
  EXPECT_EQ(first.points[2].rgb, 0x808080u);  // c projects outside: grey
  EXPECT_EQ(first.points[2].observations, 0);
  client.Apply(first);

  EXPECT_TRUE(builder.Update(map, Camera(), at_origin, bgr, cv::Mat()).points.empty());  // nothing changed

  map.MovePoint(a, {0, 0, 2.5});                  // moved
  map.MovePoint(b, {1, 0, 2.0000001});            // within the tolerance
  map.AddKeyframe(Observing({b, c}), {a, b, c});  // b and c observed more
  map.ReleasePoint(c);                            // described: stays
  const uint64_t d = map.AddPoint({0, 1, 3});
  MapDelta second = builder.Update(map, Camera(), std::nullopt, cv::Mat(), cv::Mat());
  std::vector<uint64_t> ids;
  for (const MapPointUpdate& p : second.points) ids.push_back(p.id);
  EXPECT_EQ(ids, (std::vector<uint64_t>{a, b, c, d}));
  EXPECT_EQ(second.points[0].rgb, 0x030201u);  // a keeps its first colour
  EXPECT_EQ(second.points[3].rgb, 0x808080u);  // no pose: grey
  EXPECT_EQ(second.keyframes.size(), 1u);      // the new keyframe only
  client.Apply(second);

  map.RemovePoints({a});
  MapDelta third = builder.Update(map, Camera(), std::nullopt, cv::Mat(), cv::Mat());
  EXPECT_EQ(third.removed_points, (std::vector<uint64_t>{a}));
  client.Apply(third);
  EXPECT_EQ(third.total_points, map.num_points());
  ASSERT_EQ(client.points.size(), static_cast<size_t>(map.num_points()));
  for (const auto& [id, position] : map.points_world()) {
    EXPECT_EQ(client.points.at(id).observations, map.Observations(id));
    EXPECT_LT((client.points.at(id).position_world - position).norm(), 1e-3);
  }

  map.Clear();  // a reset: every id goes
  MapDelta cleared = builder.Update(map, Camera(), std::nullopt, cv::Mat(), cv::Mat());
  client.Apply(cleared);
  EXPECT_TRUE(client.points.empty());
  EXPECT_TRUE(client.keyframes.empty());
  EXPECT_EQ(cleared.total_points, 0);
}

TEST(MapDelta, CapsEachUpdateAndCarriesTheRestOver) {
  Map map;
  for (int i = 0; i < 10; ++i) map.AddPoint({static_cast<double>(i), 0, 5});
  MapDeltaOptions options;
  options.max_points = 4;
  MapDeltaBuilder builder(options);
  ClientCopy client;
  int updates = 0;
  for (MapDelta d;; ++updates) {
    d = builder.Update(map, Camera(), std::nullopt, cv::Mat(), cv::Mat());
    EXPECT_LE(d.points.size(), 4u);
    client.Apply(d);
    if (!d.truncated) break;
  }
  EXPECT_EQ(updates, 2);  // 4 + 4 truncated, then the last 2
  EXPECT_EQ(client.points.size(), 10u);
}

TEST(MapDelta, NoPointWaitsForeverWhenMoreChangeThanAnUpdateCarries) {
  Map map;
  for (int i = 0; i < 10; ++i) map.AddPoint({static_cast<double>(i), 0, 5});
  MapDeltaOptions options;
  options.max_points = 4;
  MapDeltaBuilder builder(options);
  std::map<uint64_t, int> sends;
  for (int update = 0; update < 6; ++update) {
    for (const auto& [id, p] :
         std::map<uint64_t, Eigen::Vector3d>(map.points_world().begin(), map.points_world().end())) {
      map.MovePoint(id, p + Eigen::Vector3d(0, 0, 1));  // every point changes before every update
    }
    const MapDelta d = builder.Update(map, Camera(), std::nullopt, cv::Mat(), cv::Mat());
    EXPECT_EQ(d.points.size(), 4u);
    EXPECT_TRUE(d.truncated);
    EXPECT_TRUE(builder.Due());  // a truncated update makes the next frame due
    for (const MapPointUpdate& p : d.points) ++sends[p.id];
  }
  ASSERT_EQ(sends.size(), 10u);  // 24 sends over 10 points: each one sent twice or three times
  for (const auto& [id, n] : sends) EXPECT_GE(n, 2) << "point " << id;
}

TEST(MapDelta, IsDueEveryNthFrameAndChecksItsOptions) {
  MapDeltaOptions options;
  options.every_n_frames = 3;
  MapDeltaBuilder builder(options);
  std::vector<bool> due;
  for (int i = 0; i < 7; ++i) due.push_back(builder.Due());
  EXPECT_EQ(due, (std::vector<bool>{true, false, false, true, false, false, true}));
  options.every_n_frames = 0;
  EXPECT_EQ(options.Check().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(options.Check().message().find("every_n_frames"), std::string::npos);
  EXPECT_TRUE(MapDeltaOptions{}.Check().ok());
}

}  // namespace
}  // namespace marrt
