// Sets of frame numbers kept as sorted, disjoint ranges: the frames of a
// sequence however long take a few bytes per gap, not per frame.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace retrotrack {

class FrameSet {
 public:
  // Frames may come in any order; ascending ones extend the last range in
  // place, others are merged in batches.
  void Add(int frame);
  void AddRange(int first, int last);  // [first, last], first <= last

  bool Contains(int frame) const;
  bool empty() const;
  long long size() const;                        // frames in the set
  long long CountIn(int first, int last) const;  // in [first, last]
  // [first, last] ranges, ascending and disjoint, adjacent ones merged.
  const std::vector<std::pair<int, int>>& ranges() const;
  // Every frame, ascending (for sets known to be small).
  std::vector<int> Frames() const;
  // The first max_frames frames of this set that are not in `other`.
  std::vector<int> FirstNotIn(const FrameSet& other, size_t max_frames) const;

 private:
  void Normalize() const;

  mutable std::vector<std::pair<int, int>> ranges_;
  mutable size_t sorted_ = 0;  // ranges_[0, sorted_) are normalized
};

}  // namespace retrotrack
