// Place recognition for loop closure (beyond the thesis; after Gálvez-López and Tardós' DBoW2):
// a binary bag of words over the keyframes' ORB descriptors. A vocabulary tree (branching k,
// depth L, k-majority clustering on Hamming distance) is learnt from descriptors the session
// itself saw, so it fits whatever the camera looks at and no vocabulary file is shipped; each
// keyframe becomes a sparse tf-idf vector of its words, and an inverted file (word -> the
// keyframes holding it) scores a query against every indexed keyframe without visiting those
// that share no word. Score: the L1 similarity of the L1-normalised vectors, sum_w min(a_w, b_w),
// 1 for the same words in the same proportions, 0 for no word in common.
// Complexity: Train O(I·k·L·n) for n descriptors and I iterations a level; Word O(k·L);
// Add O(d·k·L) for d descriptors; Query O(d·k·L + sum of the query words' list lengths).
// Not thread-safe: one index belongs to one loop closer.
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct PlaceVocabularyOptions {
  int branching = 10;  // k: children of each node
  int depth = 3;       // L: levels below the root (up to k^L words)
  int iterations = 8;  // k-majority iterations at each node
  uint64_t seed = 1;   // the k-means++ choice of first centres
  absl::Status Check() const;
};

// A vocabulary tree of 256-bit (ORB) descriptors.
class PlaceVocabulary {
 public:
  using Descriptor = std::array<uint64_t, 4>;

  // Learns the tree from `descriptors` (CV_8U, 32 bytes a row, at least `branching` rows).
  static PlaceVocabulary Train(const cv::Mat& descriptors, const PlaceVocabularyOptions& options);

  bool empty() const { return nodes_.empty(); }
  int num_words() const { return num_words_; }
  // The leaf `row` of a CV_8U 32-byte descriptor matrix falls in (the nearest centre each level).
  int Word(const uint8_t* descriptor) const;
  // log(training descriptors / those that fell in `word`): rare words weigh more.
  double Idf(int word) const { return idf_[word]; }

 private:
  struct Node {
    Descriptor centre{};
    int first_child = -1;  // children are nodes [first_child, first_child + children)
    int children = 0;
    int word = -1;  // a leaf's word
  };
  void Split(int node, std::vector<Descriptor>& data, std::vector<int>& members, int level,
             const PlaceVocabularyOptions& options, uint64_t* rng);

  std::vector<Node> nodes_;
  std::vector<double> idf_;
  std::vector<int> word_counts_;
  int num_words_ = 0;
};

struct PlaceMatch {
  uint64_t keyframe_id = 0;
  double score = 0.0;  // in [0, 1]
};

class PlaceIndex {
 public:
  using BowVector = std::unordered_map<int, double>;  // word -> weight, L1-normalised

  explicit PlaceIndex(PlaceVocabulary vocabulary) : vocabulary_(std::move(vocabulary)) {}

  const PlaceVocabulary& vocabulary() const { return vocabulary_; }
  BowVector Describe(const cv::Mat& descriptors) const;
  // Indexes a keyframe (a keyframe id already indexed is replaced).
  void Add(uint64_t keyframe_id, const cv::Mat& descriptors);
  void Remove(uint64_t keyframe_id);
  bool Contains(uint64_t keyframe_id) const { return vectors_.count(keyframe_id) > 0; }
  int size() const { return static_cast<int>(vectors_.size()); }
  // The indexed keyframes that share a word with `query`, best first, at most `max_results`.
  std::vector<PlaceMatch> Query(const BowVector& query, int max_results) const;
  // The similarity of two vectors (Query's score).
  static double Score(const BowVector& a, const BowVector& b);

 private:
  PlaceVocabulary vocabulary_;
  std::unordered_map<uint64_t, BowVector> vectors_;
  std::unordered_map<int, std::vector<uint64_t>> inverted_;  // word -> keyframes holding it
};

}  // namespace marrt
