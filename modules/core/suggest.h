// "Did you mean": the candidate closest to a misspelt word, for messages
// about an unknown flag, tag, method or camera.
#pragma once

#include <string>
#include <vector>

namespace retrotrack {

// The number of single-character insertions, deletions, substitutions and
// swaps of neighbours that turn a into b (optimal string alignment).
int EditDistance(const std::string& a, const std::string& b);

// The candidate nearest to `word`, when it is near enough to be a slip (at
// most a third of the word's length, and at least 1, edits away); empty when
// none is.
std::string NearestCandidate(const std::string& word,
                             const std::vector<std::string>& candidates);

// "; did you mean 'position'?" for the nearest candidate, or "".
std::string DidYouMean(const std::string& word,
                       const std::vector<std::string>& candidates);

}  // namespace retrotrack
