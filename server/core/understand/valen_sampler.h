// VALEN — Variable Amount of Local Estimation Nodes (thesis appendix C, HyGe complexity 5.4.3):
// the image is split into Local Estimation Nodes (LEN) of variable size and every minimal sample
// is drawn inside one node, so hypotheses come from nearby features (conjectures 2 and 3: local
// information may estimate more accurately and find the winner sooner). The split is quadtree-
// like but adapts to the features, not a fixed pyramid (figure C.3 B): a node holding more than
// n_max features is split into its four quadrants, and a leaf holding fewer than its minimal
// sample is dropped (its features are still scored, only never sampled). Each node may name its
// own generator (5-point, 8-point, homography, ...): an assigner maps a node to a generator id
// and the sample size that generator needs; the caller's estimator maps the id to a solver.
// Hypotheses are scored globally, on every observation, by the robust scheme.
//
// Node choice: in proportion to the node's population by default, so every sampled feature is
// about as likely to enter a sample as under global uniform sampling and VALEN changes only the
// locality of samples, not which regions dominate; round robin (every node in turn, no draw) is
// the option that gives sparse regions as many samples as dense ones.
//
// Complexity: building O(N·depth) with depth <= max_depth; a sample costs O(log nodes + size).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/understand/sampler.h"

namespace marrt {

struct ValenOptions {
  enum class NodeSelection { kProportional, kRoundRobin };

  // n_max: a node holding more features than this is split into four quadrants.
  int max_node_features = 64;
  // A leaf holding fewer features is dropped; it never goes below the node's minimal sample.
  int min_node_features = 0;
  // Splitting stops at this depth (the root is 0), so duplicated positions cannot split forever.
  int max_depth = 8;
  NodeSelection node_selection = NodeSelection::kProportional;

  absl::Status Check() const;
};

struct LocalEstimationNode {
  // Pixel bounds [x_min, x_max) × [y_min, y_max) (the image's right and bottom edges included).
  double x_min = 0, y_min = 0, x_max = 0, y_max = 0;
  int depth = 0;
  std::vector<int> observations;  // indices of the features inside (sampling reorders them)
  int generator = 0;              // the generator its samples are for
  int sample_size = 0;            // the observations that generator needs
};

// The generator a node's samples go to. sample_size 0 keeps the sampler's own sample size.
struct NodeGenerator {
  int id = 0;
  int sample_size = 0;
};
using NodeGeneratorAssigner = std::function<NodeGenerator(const LocalEstimationNode& node)>;

// How the image was partitioned.
struct ValenPartition {
  int leaves = 0;                // nodes after splitting
  int nodes_kept = 0;            // leaves with enough features for a sample
  int nodes_dropped = 0;         // leaves with fewer features than their minimal set
  int observations_sampled = 0;  // features inside kept nodes
  int observations_dropped = 0;  // features only in dropped nodes (still scored globally)
  int deepest_node = 0;
};

class ValenSampler final : public Sampler {
 public:
  // `positions_px` are the features' pixel positions in an image_width × image_height image;
  // without an assigner every node uses generator 0 and `sample_size`.
  static absl::StatusOr<ValenSampler> Create(const ValenOptions& options, std::span<const Eigen::Vector2d> positions_px,
                                             int image_width, int image_height, int sample_size,
                                             const NodeGeneratorAssigner& assign = nullptr);

  int MinSampleSize() const override { return min_sample_size_; }
  int NumObservations() const override { return num_observations_; }

  // The kept nodes, in quadtree order (top-left, top-right, bottom-left, bottom-right).
  const std::vector<LocalEstimationNode>& nodes() const { return nodes_; }
  const ValenPartition& partition() const { return partition_; }

 protected:
  void DrawSample(Randomizer* rng, MinimalSample* sample) override;

 private:
  ValenSampler() = default;

  ValenOptions options_;
  int num_observations_ = 0;
  int min_sample_size_ = 0;
  std::vector<LocalEstimationNode> nodes_;
  std::vector<int64_t> cumulative_population_;  // over nodes_, for proportional choice
  ValenPartition partition_;
  size_t next_node_ = 0;  // round robin
};

}  // namespace marrt
