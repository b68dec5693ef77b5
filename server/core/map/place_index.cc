#include "server/core/map/place_index.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include <glog/logging.h>

#include "server/core/util/field_error.h"
#include "server/core/util/splitmix64.h"

namespace marrt {
namespace {

using Descriptor = PlaceVocabulary::Descriptor;

int Hamming(const Descriptor& a, const Descriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

Descriptor Load(const uint8_t* bytes) {
  Descriptor d;
  std::memcpy(d.data(), bytes, sizeof(d));
  return d;
}

// Bitwise majority of the members' descriptors (ties to 0).
Descriptor Majority(const std::vector<Descriptor>& data, const std::vector<int>& members) {
  std::array<int, 256> ones{};
  for (int m : members) {
    for (int b = 0; b < 256; ++b) ones[b] += static_cast<int>((data[m][b >> 6] >> (b & 63)) & 1u);
  }
  Descriptor out{};
  const int half = static_cast<int>(members.size()) / 2;
  for (int b = 0; b < 256; ++b) {
    if (ones[b] > half) out[b >> 6] |= uint64_t{1} << (b & 63);
  }
  return out;
}

}  // namespace

absl::Status PlaceVocabularyOptions::Check() const {
  if (branching < 2 || branching > 64) return InvalidField("branching", "must be in [2, 64]");
  if (depth < 1 || depth > 6) return InvalidField("depth", "must be in [1, 6]");
  if (iterations < 1) return InvalidField("iterations", "must be positive");
  return absl::OkStatus();
}

PlaceVocabulary PlaceVocabulary::Train(const cv::Mat& descriptors, const PlaceVocabularyOptions& options) {
  CHECK(options.Check().ok()) << options.Check();
  CHECK(descriptors.type() == CV_8U && descriptors.cols == 32) << "ORB descriptors expected";
  PlaceVocabulary vocabulary;
  std::vector<Descriptor> data(descriptors.rows);
  for (int r = 0; r < descriptors.rows; ++r) data[r] = Load(descriptors.ptr<uint8_t>(r));
  std::vector<int> members(data.size());
  for (size_t i = 0; i < members.size(); ++i) members[i] = static_cast<int>(i);
  vocabulary.nodes_.push_back(Node{});
  uint64_t rng = options.seed;
  vocabulary.Split(0, data, members, 0, options, &rng);
  vocabulary.idf_.resize(vocabulary.num_words_);
  for (int w = 0; w < vocabulary.num_words_; ++w) {
    vocabulary.idf_[w] = std::log(static_cast<double>(data.size()) / std::max(1, vocabulary.word_counts_[w]));
  }
  return vocabulary;
}

void PlaceVocabulary::Split(int node, std::vector<Descriptor>& data, std::vector<int>& members, int level,
                            const PlaceVocabularyOptions& options, uint64_t* rng) {
  const int k = options.branching;
  if (level == options.depth || static_cast<int>(members.size()) <= k) {
    nodes_[node].word = num_words_++;
    word_counts_.push_back(static_cast<int>(members.size()));
    return;
  }
  // k-means++ seeding on the Hamming distance, then k-majority iterations.
  std::vector<Descriptor> centres;
  centres.push_back(data[members[NextSplitMix64(rng) % members.size()]]);
  std::vector<double> nearest(members.size(), 1e18);
  while (static_cast<int>(centres.size()) < k) {
    double total = 0.0;
    for (size_t i = 0; i < members.size(); ++i) {
      const double d = Hamming(data[members[i]], centres.back());
      nearest[i] = std::min(nearest[i], d * d);
      total += nearest[i];
    }
    if (total <= 0.0) break;  // fewer distinct descriptors than children
    double pick = (NextSplitMix64(rng) >> 11) * (1.0 / 9007199254740992.0) * total;
    size_t chosen = 0;
    for (; chosen + 1 < members.size(); ++chosen) {
      pick -= nearest[chosen];
      if (pick <= 0.0) break;
    }
    centres.push_back(data[members[chosen]]);
  }
  std::vector<std::vector<int>> groups(centres.size());
  for (int it = 0; it < options.iterations; ++it) {
    for (auto& g : groups) g.clear();
    for (int m : members) {
      int best = 0, best_d = 257;
      for (size_t c = 0; c < centres.size(); ++c) {
        const int d = Hamming(data[m], centres[c]);
        if (d < best_d) best_d = d, best = static_cast<int>(c);
      }
      groups[best].push_back(m);
    }
    bool moved = false;
    for (size_t c = 0; c < centres.size(); ++c) {
      if (groups[c].empty()) continue;
      const Descriptor centre = Majority(data, groups[c]);
      moved |= centre != centres[c];
      centres[c] = centre;
    }
    if (!moved) break;
  }
  // Children for the non-empty groups, then their subtrees.
  std::vector<int> kept;
  for (size_t c = 0; c < centres.size(); ++c) {
    if (!groups[c].empty()) kept.push_back(static_cast<int>(c));
  }
  const int first = static_cast<int>(nodes_.size());
  nodes_[node].first_child = first;
  nodes_[node].children = static_cast<int>(kept.size());
  for (int c : kept) {
    Node child;
    child.centre = centres[c];
    nodes_.push_back(child);
  }
  for (size_t i = 0; i < kept.size(); ++i)
    Split(first + static_cast<int>(i), data, groups[kept[i]], level + 1, options, rng);
}

int PlaceVocabulary::Word(const uint8_t* descriptor) const {
  CHECK(!nodes_.empty()) << "an untrained vocabulary";
  const Descriptor d = Load(descriptor);
  int node = 0;
  while (nodes_[node].children > 0) {
    int best = nodes_[node].first_child, best_d = 257;
    for (int c = nodes_[node].first_child; c < nodes_[node].first_child + nodes_[node].children; ++c) {
      const int dist = Hamming(d, nodes_[c].centre);
      if (dist < best_d) best_d = dist, best = c;
    }
    node = best;
  }
  return nodes_[node].word;
}

PlaceIndex::BowVector PlaceIndex::Describe(const cv::Mat& descriptors) const {
  BowVector v;
  for (int r = 0; r < descriptors.rows; ++r) {
    const int w = vocabulary_.Word(descriptors.ptr<uint8_t>(r));
    v[w] += vocabulary_.Idf(w);
  }
  double sum = 0.0;
  for (const auto& [w, x] : v) sum += x;
  if (sum > 0.0) {
    for (auto& [w, x] : v) x /= sum;
  }
  return v;
}

void PlaceIndex::Add(uint64_t keyframe_id, const cv::Mat& descriptors) {
  Remove(keyframe_id);
  BowVector v = Describe(descriptors);
  for (const auto& [w, x] : v) inverted_[w].push_back(keyframe_id);
  vectors_.emplace(keyframe_id, std::move(v));
}

void PlaceIndex::Remove(uint64_t keyframe_id) {
  const auto it = vectors_.find(keyframe_id);
  if (it == vectors_.end()) return;
  for (const auto& [w, x] : it->second) {
    std::vector<uint64_t>& list = inverted_[w];
    list.erase(std::remove(list.begin(), list.end(), keyframe_id), list.end());
    if (list.empty()) inverted_.erase(w);
  }
  vectors_.erase(it);
}

double PlaceIndex::Score(const BowVector& a, const BowVector& b) {
  const BowVector& small = a.size() <= b.size() ? a : b;
  const BowVector& large = a.size() <= b.size() ? b : a;
  double score = 0.0;
  for (const auto& [w, x] : small) {
    const auto it = large.find(w);
    if (it != large.end()) score += std::min(x, it->second);
  }
  return score;
}

std::vector<PlaceMatch> PlaceIndex::Query(const BowVector& query, int max_results) const {
  std::unordered_map<uint64_t, double> scores;
  for (const auto& [w, x] : query) {
    const auto list = inverted_.find(w);
    if (list == inverted_.end()) continue;
    for (uint64_t id : list->second) scores[id] += std::min(x, vectors_.at(id).at(w));
  }
  std::vector<PlaceMatch> out;
  out.reserve(scores.size());
  for (const auto& [id, s] : scores) out.push_back({id, s});
  std::sort(out.begin(), out.end(), [](const PlaceMatch& a, const PlaceMatch& b) {
    return a.score != b.score ? a.score > b.score : a.keyframe_id < b.keyframe_id;
  });
  if (static_cast<int>(out.size()) > max_results) out.resize(std::max(0, max_results));
  return out;
}

}  // namespace marrt
