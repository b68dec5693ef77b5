#include "server/core/understand/valen_sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

constexpr int kMaxDepthLimit = 24;

// Splits `node` into its four quadrants (top-left, top-right, bottom-left, bottom-right); a
// feature on a middle line goes to the right or lower quadrant.
std::vector<LocalEstimationNode> Quadrants(const LocalEstimationNode& node,
                                           std::span<const Eigen::Vector2d> positions) {
  const double x_mid = 0.5 * (node.x_min + node.x_max), y_mid = 0.5 * (node.y_min + node.y_max);
  std::vector<LocalEstimationNode> children(4);
  for (int q = 0; q < 4; ++q) {
    LocalEstimationNode& c = children[q];
    const bool right = q % 2 == 1, bottom = q >= 2;
    c.x_min = right ? x_mid : node.x_min;
    c.x_max = right ? node.x_max : x_mid;
    c.y_min = bottom ? y_mid : node.y_min;
    c.y_max = bottom ? node.y_max : y_mid;
    c.depth = node.depth + 1;
  }
  for (int i : node.observations) {
    const Eigen::Vector2d& p = positions[i];
    children[(p.x() >= x_mid ? 1 : 0) + (p.y() >= y_mid ? 2 : 0)].observations.push_back(i);
  }
  return children;
}

}  // namespace

absl::Status ValenOptions::Check() const {
  if (max_node_features < 1) {
    return InvalidField("max_node_features", absl::StrCat("must be >= 1, got ", max_node_features));
  }
  if (min_node_features < 0) {
    return InvalidField("min_node_features", absl::StrCat("must be >= 0, got ", min_node_features));
  }
  if (max_depth < 0 || max_depth > kMaxDepthLimit) {
    return InvalidField("max_depth", absl::StrCat("must be in [0, ", kMaxDepthLimit, "], got ", max_depth));
  }
  return absl::OkStatus();
}

absl::StatusOr<ValenSampler> ValenSampler::Create(const ValenOptions& options,
                                                  std::span<const Eigen::Vector2d> positions_px, int image_width,
                                                  int image_height, int sample_size,
                                                  const NodeGeneratorAssigner& assign) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (sample_size < 1) return InvalidField("sample_size", absl::StrCat("must be >= 1, got ", sample_size));
  if (image_width < 1 || image_height < 1) {
    return InvalidField("image_size", absl::StrCat("must be positive, got ", image_width, "x", image_height));
  }
  if (static_cast<int64_t>(positions_px.size()) > std::numeric_limits<int>::max()) {
    return InvalidField("positions_px", "too many observations");
  }
  for (size_t i = 0; i < positions_px.size(); ++i) {
    const Eigen::Vector2d& p = positions_px[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || p.x() < 0 || p.y() < 0 || p.x() > image_width ||
        p.y() > image_height) {
      return InvalidField(
          absl::StrCat("positions_px[", i, "]"),
          absl::StrCat("(", p.x(), ", ", p.y(), ") is not inside the ", image_width, "x", image_height, " image"));
    }
  }
  if (static_cast<int>(positions_px.size()) < sample_size) {
    return InvalidField(
        "positions_px",
        absl::StrCat(positions_px.size(), " observations are fewer than the minimal sample of ", sample_size));
  }

  ValenSampler sampler;
  sampler.options_ = options;
  sampler.num_observations_ = static_cast<int>(positions_px.size());

  // Depth-first splitting keeps the leaves in quadtree order.
  LocalEstimationNode root;
  root.x_max = image_width;
  root.y_max = image_height;
  root.observations.resize(positions_px.size());
  std::iota(root.observations.begin(), root.observations.end(), 0);
  std::vector<LocalEstimationNode> stack;
  stack.push_back(std::move(root));
  ValenPartition& partition = sampler.partition_;
  while (!stack.empty()) {
    LocalEstimationNode node = std::move(stack.back());
    stack.pop_back();
    if (static_cast<int>(node.observations.size()) > options.max_node_features && node.depth < options.max_depth) {
      std::vector<LocalEstimationNode> children = Quadrants(node, positions_px);
      for (int q = 3; q >= 0; --q) stack.push_back(std::move(children[q]));
      continue;
    }
    ++partition.leaves;
    partition.deepest_node = std::max(partition.deepest_node, node.depth);
    const NodeGenerator generator = assign ? assign(node) : NodeGenerator{};
    if (generator.sample_size < 0) {
      return InvalidField("assign.sample_size", absl::StrCat("must be >= 0, got ", generator.sample_size));
    }
    node.generator = generator.id;
    node.sample_size = generator.sample_size > 0 ? generator.sample_size : sample_size;
    const int needed = std::max(node.sample_size, options.min_node_features);
    if (static_cast<int>(node.observations.size()) < needed) {
      ++partition.nodes_dropped;
      partition.observations_dropped += static_cast<int>(node.observations.size());
      continue;
    }
    ++partition.nodes_kept;
    partition.observations_sampled += static_cast<int>(node.observations.size());
    sampler.nodes_.push_back(std::move(node));
  }
  if (sampler.nodes_.empty()) {
    return InvalidField(
        "max_node_features",
        absl::StrCat("every one of the ", partition.leaves,
                     " Local Estimation Nodes holds fewer features than its minimal sample; raise n_max"));
  }
  sampler.min_sample_size_ = std::numeric_limits<int>::max();
  int64_t population = 0;
  for (const LocalEstimationNode& node : sampler.nodes_) {
    sampler.min_sample_size_ = std::min(sampler.min_sample_size_, node.sample_size);
    population += static_cast<int64_t>(node.observations.size());
    sampler.cumulative_population_.push_back(population);
  }
  return sampler;
}

void ValenSampler::DrawSample(Randomizer* rng, MinimalSample* sample) {
  size_t n;
  if (options_.node_selection == ValenOptions::NodeSelection::kRoundRobin) {
    n = next_node_;
    next_node_ = (next_node_ + 1) % nodes_.size();
  } else {
    const int64_t u = static_cast<int64_t>(rng->UniformInt(static_cast<uint64_t>(cumulative_population_.back())));
    n = static_cast<size_t>(std::upper_bound(cumulative_population_.begin(), cumulative_population_.end(), u) -
                            cumulative_population_.begin());
  }
  LocalEstimationNode& node = nodes_[n];
  DrawDistinct(rng, node.observations, node.sample_size, &sample->indices);
  sample->generator = node.generator;
  sample->node = static_cast<int>(n);
}

}  // namespace marrt
