// Samplers (thesis 4.4.2) draw minimal samples without repetition: uniform and weighted over all
// observations, and VALEN (appendix C) inside Local Estimation Nodes — nodes split while they
// hold more than n_max features, nodes with fewer than a minimal set dropped, one node and one
// generator per sample. Bad input is a Status naming the field, never a crash.
#include "server/core/understand/sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "server/core/understand/valen_sampler.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

bool Distinct(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return std::adjacent_find(v.begin(), v.end()) == v.end();
}

TEST(UniformSampler, DrawsDistinctIndicesInRangeAtOneDrawPerIndex) {
  auto sampler = UniformSampler::Create(20, 5);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  Randomizer rng(1);
  MinimalSample sample;
  for (int i = 0; i < 1000; ++i) {
    sampler->Draw(&rng, &sample);
    ASSERT_EQ(sample.indices.size(), 5u);
    ASSERT_TRUE(Distinct(sample.indices));
    for (int j : sample.indices) ASSERT_TRUE(j >= 0 && j < 20);
    EXPECT_EQ(sample.generator, 0);
    EXPECT_EQ(sample.node, -1);
  }
  EXPECT_EQ(sampler->report().samples, 1000);
  EXPECT_EQ(sampler->report().draws, 5000);  // a rejection has probability < 20 / 2^64
  EXPECT_EQ(sampler->report().draws, rng.draws());
}

TEST(UniformSampler, EveryObservationIsEquallyLikely) {
  auto sampler = UniformSampler::Create(10, 3);
  ASSERT_TRUE(sampler.ok());
  Randomizer rng(2);
  MinimalSample sample;
  std::vector<int> counts(10, 0);
  constexpr int kSamples = 20000;
  for (int i = 0; i < kSamples; ++i) {
    sampler->Draw(&rng, &sample);
    for (int j : sample.indices) ++counts[j];
  }
  const double expected = kSamples * 3 / 10.0;
  for (int c : counts) EXPECT_NEAR(c, expected, 0.05 * expected);
}

TEST(UniformSampler, SameSeedSameSamples) {
  auto a = UniformSampler::Create(100, 5);
  auto b = UniformSampler::Create(100, 5);
  ASSERT_TRUE(a.ok() && b.ok());
  Randomizer ra(77), rb(77);
  MinimalSample sa, sb;
  for (int i = 0; i < 100; ++i) {
    a->Draw(&ra, &sa);
    b->Draw(&rb, &sb);
    ASSERT_EQ(sa.indices, sb.indices);
  }
}

TEST(UniformSampler, RefusesFewerObservationsThanTheMinimalSample) {
  auto sampler = UniformSampler::Create(4, 5);
  ASSERT_FALSE(sampler.ok());
  EXPECT_EQ(sampler.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(sampler.status()), "num_observations");
  EXPECT_EQ(ErrorField(UniformSampler::Create(10, 0).status()), "sample_size");
}

TEST(WeightedSampler, NeverDrawsZeroWeightsAndFollowsTheWeights) {
  const std::vector<double> weights = {1, 0, 2, 0, 3, 4, 0, 10};
  auto sampler = WeightedSampler::Create(weights, 1);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  Randomizer rng(3);
  MinimalSample sample;
  std::vector<int> counts(weights.size(), 0);
  constexpr int kSamples = 40000;
  for (int i = 0; i < kSamples; ++i) {
    sampler->Draw(&rng, &sample);
    ++counts[sample.indices[0]];
  }
  for (size_t i = 0; i < weights.size(); ++i) {
    const double expected = kSamples * weights[i] / 20.0;
    if (weights[i] == 0) {
      EXPECT_EQ(counts[i], 0) << i;
    } else {
      EXPECT_NEAR(counts[i], expected, 0.05 * expected + 30) << i;
    }
  }
}

TEST(WeightedSampler, SamplesHoldNoRepetitionEvenWhenOneWeightDominates) {
  std::vector<double> weights(30, 1.0);
  weights[7] = 1e300;
  auto sampler = WeightedSampler::Create(weights, 5);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  Randomizer rng(4);
  MinimalSample sample;
  for (int i = 0; i < 200; ++i) {
    sampler->Draw(&rng, &sample);
    ASSERT_EQ(sample.indices.size(), 5u);
    ASSERT_TRUE(Distinct(sample.indices));
    EXPECT_EQ(sample.indices[0], 7);
  }
  EXPECT_EQ(sampler->report().samples, 200);
  EXPECT_EQ(sampler->report().draws, rng.draws());
}

TEST(WeightedSampler, RefusesNanNegativeAndTooFewPositiveWeights) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto bad = WeightedSampler::Create(std::vector<double>{1, 1, nan, 1}, 2);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(ErrorField(bad.status()), "weights[2]");
  EXPECT_EQ(ErrorField(WeightedSampler::Create(std::vector<double>{1, -1, 1}, 2).status()), "weights[1]");
  EXPECT_EQ(ErrorField(WeightedSampler::Create(std::vector<double>{1, 0, 0, 1}, 3).status()), "weights");
  EXPECT_EQ(ErrorField(WeightedSampler::Create(std::vector<double>{1e308, 1e308, 1}, 2).status()), "weights");
  EXPECT_EQ(
      ErrorField(WeightedSampler::Create(std::vector<double>{1, std::numeric_limits<double>::infinity()}, 1).status()),
      "weights[1]");
}

// 640x480 image: the top-left quadrant holds 25 features in each of its four sub-quadrants
// (100 > n_max = 50, so it splits again), the top-right 20, the bottom-left none and the
// bottom-right 3 (fewer than a sample of 4: dropped). Indices: 0..99 top-left, 100..119
// top-right, 120..122 bottom-right.
std::vector<Eigen::Vector2d> QuadtreeScene() {
  std::vector<Eigen::Vector2d> p;
  const double sub_x[2] = {0, 160}, sub_y[2] = {0, 120};
  for (int q = 0; q < 4; ++q) {
    for (int k = 0; k < 25; ++k) {
      p.emplace_back(sub_x[q % 2] + 5 + 6 * (k % 5), sub_y[q / 2] + 5 + 6 * (k / 5));
    }
  }
  for (int k = 0; k < 20; ++k) p.emplace_back(330 + 10 * k, 10 + 10 * k);
  for (int k = 0; k < 3; ++k) p.emplace_back(400 + 50 * k, 300 + 40 * k);
  return p;
}

ValenOptions Nmax50() {
  ValenOptions options;
  options.max_node_features = 50;
  return options;
}

TEST(ValenSampler, SplitsNodesAboveNmaxAndDropsNodesBelowTheMinimalSet) {
  const auto positions = QuadtreeScene();
  auto sampler = ValenSampler::Create(Nmax50(), positions, 640, 480, 4);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  const ValenPartition& part = sampler->partition();
  EXPECT_EQ(part.leaves, 7);  // 4 sub-quadrants + top-right + bottom-left + bottom-right
  EXPECT_EQ(part.nodes_kept, 5);
  EXPECT_EQ(part.nodes_dropped, 2);
  EXPECT_EQ(part.observations_sampled, 120);
  EXPECT_EQ(part.observations_dropped, 3);
  EXPECT_EQ(part.deepest_node, 2);

  const auto& nodes = sampler->nodes();
  ASSERT_EQ(nodes.size(), 5u);
  // Quadtree order: the top-left's four children, then the top-right quadrant.
  const double expected_bounds[5][4] = {
      {0, 0, 160, 120}, {160, 0, 320, 120}, {0, 120, 160, 240}, {160, 120, 320, 240}, {320, 0, 640, 240}};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(nodes[i].x_min, expected_bounds[i][0]) << i;
    EXPECT_EQ(nodes[i].y_min, expected_bounds[i][1]) << i;
    EXPECT_EQ(nodes[i].x_max, expected_bounds[i][2]) << i;
    EXPECT_EQ(nodes[i].y_max, expected_bounds[i][3]) << i;
    EXPECT_EQ(nodes[i].observations.size(), i < 4 ? 25u : 20u) << i;
    EXPECT_LE(static_cast<int>(nodes[i].observations.size()), 50);
    EXPECT_EQ(nodes[i].depth, i < 4 ? 2 : 1);
  }
}

TEST(ValenSampler, EverySampleLiesInsideOneNodeAndDroppedFeaturesAreNeverSampled) {
  const auto positions = QuadtreeScene();
  auto sampler = ValenSampler::Create(Nmax50(), positions, 640, 480, 4);
  ASSERT_TRUE(sampler.ok());
  Randomizer rng(8);
  MinimalSample sample;
  std::vector<int> per_node(5, 0);
  constexpr int kSamples = 12000;
  for (int i = 0; i < kSamples; ++i) {
    sampler->Draw(&rng, &sample);
    ASSERT_GE(sample.node, 0);
    ASSERT_LT(sample.node, 5);
    ASSERT_EQ(sample.indices.size(), 4u);
    ASSERT_TRUE(Distinct(sample.indices));
    const LocalEstimationNode& node = sampler->nodes()[sample.node];
    for (int j : sample.indices) {
      ASSERT_LT(j, 120) << "a feature of a dropped node was sampled";
      ASSERT_GE(positions[j].x(), node.x_min);
      ASSERT_LT(positions[j].x(), node.x_max);
      ASSERT_GE(positions[j].y(), node.y_min);
      ASSERT_LT(positions[j].y(), node.y_max);
    }
    ++per_node[sample.node];
  }
  // Nodes are chosen in proportion to their population: 25, 25, 25, 25, 20 of 120.
  for (int i = 0; i < 5; ++i) {
    const double expected = kSamples * (i < 4 ? 25.0 : 20.0) / 120.0;
    EXPECT_NEAR(per_node[i], expected, 0.06 * expected) << i;
  }
  EXPECT_EQ(sampler->report().samples, kSamples);
  EXPECT_EQ(sampler->report().draws, rng.draws());
}

TEST(ValenSampler, RoundRobinVisitsEveryNodeInTurn) {
  const auto positions = QuadtreeScene();
  ValenOptions options = Nmax50();
  options.node_selection = ValenOptions::NodeSelection::kRoundRobin;
  auto sampler = ValenSampler::Create(options, positions, 640, 480, 4);
  ASSERT_TRUE(sampler.ok());
  Randomizer rng(9);
  MinimalSample sample;
  for (int i = 0; i < 12; ++i) {
    sampler->Draw(&rng, &sample);
    EXPECT_EQ(sample.node, i % 5);
  }
  EXPECT_EQ(sampler->report().draws, 12 * 4);  // no draw spent on the node
}

TEST(ValenSampler, EachNodeMayNameItsOwnGenerator) {
  const auto positions = QuadtreeScene();
  // The top-right quadrant (depth 1) gets generator 1 with samples of 8 (an 8-point solver, say).
  auto assign = [](const LocalEstimationNode& node) {
    return node.depth == 1 ? NodeGenerator{.id = 1, .sample_size = 8} : NodeGenerator{};
  };
  auto sampler = ValenSampler::Create(Nmax50(), positions, 640, 480, 4, assign);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  EXPECT_EQ(sampler->MinSampleSize(), 4);
  Randomizer rng(10);
  MinimalSample sample;
  std::set<int> generators;
  for (int i = 0; i < 500; ++i) {
    sampler->Draw(&rng, &sample);
    const LocalEstimationNode& node = sampler->nodes()[sample.node];
    EXPECT_EQ(sample.generator, node.generator);
    EXPECT_EQ(static_cast<int>(sample.indices.size()), node.depth == 1 ? 8 : 4);
    generators.insert(sample.generator);
  }
  EXPECT_EQ(generators, (std::set<int>{0, 1}));
}

TEST(ValenSampler, MaxDepthStopsSplittingDuplicatedPositions) {
  std::vector<Eigen::Vector2d> positions(100, Eigen::Vector2d(100, 100));
  ValenOptions options;
  options.max_node_features = 10;
  options.max_depth = 5;
  auto sampler = ValenSampler::Create(options, positions, 640, 480, 5);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  EXPECT_EQ(sampler->partition().deepest_node, 5);
  EXPECT_EQ(sampler->partition().nodes_kept, 1);
  EXPECT_EQ(sampler->nodes()[0].observations.size(), 100u);
}

TEST(ValenSampler, RefusesBadInputNamingTheField) {
  auto positions = QuadtreeScene();
  positions[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ErrorField(ValenSampler::Create(Nmax50(), positions, 640, 480, 4).status()), "positions_px[3]");
  positions[3] = Eigen::Vector2d(700, 10);
  EXPECT_EQ(ErrorField(ValenSampler::Create(Nmax50(), positions, 640, 480, 4).status()), "positions_px[3]");
  positions = QuadtreeScene();
  EXPECT_EQ(ErrorField(ValenSampler::Create(Nmax50(), positions, 0, 480, 4).status()), "image_size");
  EXPECT_EQ(
      ErrorField(
          ValenSampler::Create(Nmax50(), std::vector<Eigen::Vector2d>(3, Eigen::Vector2d(1, 1)), 640, 480, 4).status()),
      "positions_px");
  ValenOptions bad;
  bad.max_node_features = 0;
  EXPECT_EQ(ErrorField(ValenSampler::Create(bad, positions, 640, 480, 4).status()), "max_node_features");
  bad = ValenOptions{};
  bad.max_depth = -1;
  EXPECT_EQ(ErrorField(ValenSampler::Create(bad, positions, 640, 480, 4).status()), "max_depth");
  // Splitting 10 scattered features with n_max = 2 leaves no node with a sample of 4.
  std::vector<Eigen::Vector2d> sparse;
  for (int k = 0; k < 10; ++k) sparse.emplace_back(10 + 60 * k, 10 + 45 * k);
  ValenOptions tiny;
  tiny.max_node_features = 2;
  auto none = ValenSampler::Create(tiny, sparse, 640, 480, 4);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(ErrorField(none.status()), "max_node_features");
}

}  // namespace
}  // namespace marrt
