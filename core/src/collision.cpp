#include "untangle/core/collision.h"

#include <algorithm>
#include <map>

namespace untangle {

std::vector<IntersectionPeriod> intersectionPeriods(std::span<const std::vector<LimbPair>> perSample) {
  std::map<LimbPair, std::vector<int>> samples;
  for (size_t s = 0; s < perSample.size(); ++s)
    for (const LimbPair& p : perSample[s]) samples[p].push_back(static_cast<int>(s));
  std::vector<IntersectionPeriod> periods;
  for (const auto& [pair, list] : samples) {
    for (size_t i = 0; i < list.size();) {
      size_t j = i;
      while (j + 1 < list.size() && list[j + 1] == list[j] + 1) ++j;
      periods.push_back({pair, list[i], list[j]});
      i = j + 1;
    }
  }
  return periods;
}

long long collisionCount(std::span<const std::vector<LimbPair>> perSample) {
  long long n = 0;
  for (const auto& s : perSample) n += static_cast<long long>(s.size());
  return n;
}

}  // namespace untangle
