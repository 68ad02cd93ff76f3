#include "modules/core/frame_set.h"

#include <algorithm>

namespace retrotrack {

void FrameSet::Add(int frame) { AddRange(frame, frame); }

void FrameSet::AddRange(int first, int last) {
  // The common case, a sequence in order: the last range grows.
  if (sorted_ == ranges_.size() && !ranges_.empty()) {
    std::pair<int, int>& back = ranges_.back();
    if (first >= back.first && static_cast<long long>(first) <= back.second + 1LL) {
      back.second = std::max(back.second, last);
      return;
    }
    if (first > back.second) {
      ranges_.emplace_back(first, last);
      ++sorted_;
      return;
    }
  } else if (ranges_.empty()) {
    ranges_.emplace_back(first, last);
    sorted_ = 1;
    return;
  }
  // Out of order: kept aside and merged once as many are waiting as are
  // sorted, so that n frames in any order cost O(n log n).
  ranges_.emplace_back(first, last);
  if (ranges_.size() - sorted_ > std::max<size_t>(sorted_, 1024)) Normalize();
}

void FrameSet::Normalize() const {
  if (sorted_ == ranges_.size()) return;
  std::sort(ranges_.begin(), ranges_.end());
  size_t out = 0;
  for (size_t i = 1; i < ranges_.size(); ++i) {
    if (static_cast<long long>(ranges_[i].first) <= ranges_[out].second + 1LL) {
      ranges_[out].second = std::max(ranges_[out].second, ranges_[i].second);
    } else {
      ranges_[++out] = ranges_[i];
    }
  }
  ranges_.resize(ranges_.empty() ? 0 : out + 1);
  sorted_ = ranges_.size();
}

bool FrameSet::Contains(int frame) const {
  Normalize();
  const auto it =
      std::upper_bound(ranges_.begin(), ranges_.end(), frame,
                       [](int f, const std::pair<int, int>& r) { return f < r.first; });
  return it != ranges_.begin() && frame <= std::prev(it)->second;
}

bool FrameSet::empty() const { return ranges_.empty(); }

long long FrameSet::size() const {
  Normalize();
  long long n = 0;
  for (const auto& [first, last] : ranges_)
    n += static_cast<long long>(last) - first + 1;
  return n;
}

long long FrameSet::CountIn(int first, int last) const {
  Normalize();
  long long n = 0;
  for (const auto& [a, b] : ranges_) {
    const long long lo = std::max(a, first), hi = std::min(b, last);
    if (lo <= hi) n += hi - lo + 1;
  }
  return n;
}

const std::vector<std::pair<int, int>>& FrameSet::ranges() const {
  Normalize();
  return ranges_;
}

std::vector<int> FrameSet::Frames() const {
  std::vector<int> frames;
  for (const auto& [first, last] : ranges()) {
    for (long long f = first; f <= last; ++f) frames.push_back(static_cast<int>(f));
  }
  return frames;
}

std::vector<int> FrameSet::FirstNotIn(const FrameSet& other, size_t max_frames) const {
  std::vector<int> out;
  const auto& theirs = other.ranges();
  size_t j = 0;
  for (const auto& [first, last] : ranges()) {
    long long f = first;
    while (f <= last && out.size() < max_frames) {
      while (j < theirs.size() && theirs[j].second < f) ++j;
      if (j < theirs.size() && theirs[j].first <= f) {
        f = static_cast<long long>(theirs[j].second) + 1;  // skip what other has
      } else {
        const long long stop =
            j < theirs.size() ? std::min<long long>(last, theirs[j].first - 1LL) : last;
        for (; f <= stop && out.size() < max_frames; ++f)
          out.push_back(static_cast<int>(f));
      }
    }
    if (out.size() >= max_frames) break;
  }
  return out;
}

}  // namespace retrotrack
