// The part every backend shares: the queries over the setup's checked pairs, and the statistics.
// A backend implements setPose() and pairCollides(a, b) for one checked pair.
#pragma once

#include <algorithm>
#include <memory>

#include "untangle/collision/setup.h"

namespace untangle {

class PairBackend : public CollisionBackend {
 public:
  explicit PairBackend(std::shared_ptr<const CollisionSetup> setup) : setup_(std::move(setup)) {}

  void collidingPairs(std::vector<LimbPair>& out) override {
    out.clear();
    for (const LimbPair& p : setup_->checkedPairs())
      if (pairCollides(p.a, p.b)) out.push_back(p);
  }
  bool collides(int limb) override {
    for (int other : setup_->partners(limb))
      if (pairCollides(limb, other)) return true;
    return false;
  }
  bool collidesExcept(int limb, std::span<const int> except) override {
    for (int other : setup_->partners(limb))
      if (std::find(except.begin(), except.end(), other) == except.end() && pairCollides(limb, other)) return true;
    return false;
  }
  double overlap(int a, int b) override { return pairOverlap(a, b); }
  const CollisionStats& stats() const override { return stats_; }
  void resetStats() override { stats_ = {}; }

 protected:
  /// Whether checked pair (a, b) collides at the current pose.
  virtual bool pairCollides(int a, int b) = 0;
  /// overlap(a, b) for a checked pair; a backend without a measure of depth gives 1 when colliding.
  virtual double pairOverlap(int a, int b) { return pairCollides(a, b) ? 1.0 : 0.0; }

  std::shared_ptr<const CollisionSetup> setup_;
  CollisionStats stats_;
};

}  // namespace untangle
