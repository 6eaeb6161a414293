// The capsule backend: one capsule per limb, moving rigidly with the limb's node — the fast
// approximation of the mesh backend, for coarse checks and quick plans.
//
// The fit, in the limb node's frame at rest (all nodes at rest TRS, skinned triangles skinned by
// the rest transforms): the axis is the principal direction of the limb's triangle vertices
// (largest eigenvector of their covariance); the radius is the median distance of a vertex from
// the capsule's core — the limb's own thickness, not the largest distance, which a shoulder flange
// or a hip skirt of skinned vertices drives far out; the ends are the vertices' extremes along the
// axis, pulled in by the radius (so the caps end where the surface ends). The core is the axis
// between those ends as the median distance from the whole axis line sets them; measured to it,
// a vertex past an end counts its distance to that end, as the cap's surface does, not only to the
// line (on the shared scenarios: 0.79–1.77× the mesh backend's collisions, against 0.57–2.01× from
// the line alone). About half the surface
// lies outside its capsule: contacts are missed where two limbs only graze, and found where they
// pass into each other. The skin offset D shrinks every radius by D.
//
// The rest-pose rule (docs/COLLISION_POLICY.md 5b) on the capsules' own shapes: a checked pair
// whose capsules already overlap at rest is not tested, as the mesh backend does not test a pair
// whose surfaces intersect at rest — else two capsules meeting at a joint would collide in every
// pose.
#include <algorithm>
#include <cmath>

#include "untangle/collision/backends.h"
#include "untangle/collision/pair_backend.h"
#include "untangle/collision/posed_meshes.h"

namespace untangle {
namespace {

struct Capsule {
  Vec3 p0{0.0}, p1{0.0};  // in the limb node's frame
  double radius = 0.0;
};

// Squared distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection,
// 5.1.9 "Closest Points of Two Line Segments").
double segmentDistance2(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = glm::dot(d1, d1), e = glm::dot(d2, d2), f = glm::dot(d2, r);
  double s, t;
  if (a <= 1e-300 && e <= 1e-300) return glm::dot(r, r);
  if (a <= 1e-300) {
    s = 0.0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = glm::dot(d1, r);
    if (e <= 1e-300) {
      t = 0.0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = glm::dot(d1, d2), denom = a * e - b * b;
      s = denom != 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) t = 0.0, s = std::clamp(-c / a, 0.0, 1.0);
      else if (t > 1.0) t = 1.0, s = std::clamp((b - c) / a, 0.0, 1.0);
    }
  }
  const Vec3 d = (p1 + d1 * s) - (p2 + d2 * t);
  return glm::dot(d, d);
}

Vec3 principalAxis(const std::vector<Vec3>& points, const Vec3& mean) {
  Mat3 cov(0.0);
  for (const Vec3& p : points) {
    const Vec3 d = p - mean;
    for (int c = 0; c < 3; ++c) cov[c] += d * d[c];
  }
  Vec3 axis(0.577, 0.577, 0.578);  // power iteration from a fixed start: deterministic
  for (int i = 0; i < 64; ++i) {
    const Vec3 next = cov * axis;
    const double len = glm::length(next);
    if (len == 0.0) return Vec3(0, 1, 0);
    axis = next / len;
  }
  return axis;
}

Capsule fit(const std::vector<Vec3>& points) {
  if (points.empty()) return {};
  Vec3 mean(0.0);
  for (const Vec3& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  const Vec3 axis = principalAxis(points, mean);
  double lo = 1e300, hi = -1e300;  // the extremes along the axis
  for (const Vec3& p : points) {
    const double t = glm::dot(p - mean, axis);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  // The median distance of a vertex from the axis between `from` and `to` (each point measured
  // to the nearest point of that segment), and the segment it leaves: the extremes pulled in by it.
  std::vector<double> distance(points.size());
  auto radiusFrom = [&](double from, double to, double& a, double& b) {
    for (size_t i = 0; i < points.size(); ++i) {
      const double t = std::clamp(glm::dot(points[i] - mean, axis), from, to);
      distance[i] = glm::length((points[i] - mean) - t * axis);
    }
    std::nth_element(distance.begin(), distance.begin() + static_cast<std::ptrdiff_t>(distance.size() / 2), distance.end());
    const double r = distance[distance.size() / 2];
    a = lo + r, b = hi - r;
    if (a > b) a = b = 0.5 * (a + b);
    return r;
  };
  double a = 0.0, b = 0.0;
  radiusFrom(-1e300, 1e300, a, b);               // from the axis line: the segment
  const double radius = radiusFrom(a, b, a, b);  // from that segment: the radius and the segment kept
  return {mean + a * axis, mean + b * axis, radius};
}

class CapsuleBackend final : public PairBackend {
 public:
  explicit CapsuleBackend(std::shared_ptr<const CollisionSetup> setup) : PairBackend(std::move(setup)) {
    const Character& c = setup_->character();
    const Skeleton& skeleton = c.skeleton;
    std::vector<Mat4> rest(static_cast<size_t>(skeleton.nodeCount()));
    computeWorld(skeleton, Pose::rest(skeleton), rest);
    // Fitted to the exact surfaces; D is taken off the radius instead.
    PosedMeshes posed(*setup_, false);
    posed.setPose(rest, nullptr);
    capsules_.resize(static_cast<size_t>(skeleton.nodeCount()));
    for (int limb : setup_->limbs()) {
      const Mat4 toLimb = glm::inverse(rest[static_cast<size_t>(limb)]);
      std::vector<Vec3> points;
      for (int p : setup_->partsOf(limb)) {
        const LimbPart& part = setup_->parts()[static_cast<size_t>(p)];
        const auto pos = posed.positions(part.instance);
        const auto& idx = c.meshes[static_cast<size_t>(part.instance)].mesh.indices;
        for (uint32_t t : part.triangles)
          for (uint32_t k = 0; k < 3; ++k) points.push_back(transformPoint(toLimb, pos[idx[3 * t + k]]));
      }
      capsules_[static_cast<size_t>(limb)] = fit(points);
    }
    world_.assign(capsules_.size(), {});
    // The rest-pose rule on the capsules themselves (see the top of the file).
    setPose(rest, Pose::rest(skeleton));
    limbIndex_.assign(static_cast<size_t>(skeleton.nodeCount()), 0);
    for (size_t i = 0; i < setup_->limbs().size(); ++i) limbIndex_[static_cast<size_t>(setup_->limbs()[i])] = i;
    restOverlap_.assign(setup_->limbs().size() * setup_->limbs().size(), false);  // at most 1,024² (io's limb bound)
    for (const LimbPair& p : setup_->checkedPairs())
      if (capsulesOverlap(p.a, p.b)) restOverlap_[pairIndex(p.a, p.b)] = restOverlap_[pairIndex(p.b, p.a)] = true;
    stats_ = {};
  }

  std::string_view name() const override { return "capsule"; }
  bool approximate() const override { return true; }
  void setPose(std::span<const Mat4> world, const Pose&) override {
    for (int limb : setup_->limbs()) {
      const Mat4& m = world[static_cast<size_t>(limb)];
      const Capsule& c = capsules_[static_cast<size_t>(limb)];
      const double scale = volumeScale(Mat3(m));
      world_[static_cast<size_t>(limb)] = {transformPoint(m, c.p0), transformPoint(m, c.p1), std::max(0.0, c.radius * scale - setup_->skin())};
    }
    ++stats_.poses;
  }

 private:
  bool pairCollides(int a, int b) override {
    ++stats_.pairQueries;
    if (restOverlap_[pairIndex(a, b)]) return false;
    ++stats_.exactTests;
    return capsulesOverlap(a, b);
  }
  double pairOverlap(int a, int b) override {
    if (!pairCollides(a, b)) return 0.0;
    const Capsule& x = world_[static_cast<size_t>(a)];
    const Capsule& y = world_[static_cast<size_t>(b)];
    // The penetration depth; touching counts as colliding, so it is never below a positive floor.
    return std::max(x.radius + y.radius - std::sqrt(segmentDistance2(x.p0, x.p1, y.p0, y.p1)), 1e-12);
  }
  bool capsulesOverlap(int a, int b) const {
    const Capsule& x = world_[static_cast<size_t>(a)];
    const Capsule& y = world_[static_cast<size_t>(b)];
    const double r = x.radius + y.radius;
    return segmentDistance2(x.p0, x.p1, y.p0, y.p1) <= r * r;
  }

  std::vector<Capsule> capsules_, world_;
  size_t pairIndex(int a, int b) const {
    return limbIndex_[static_cast<size_t>(a)] * setup_->limbs().size() + limbIndex_[static_cast<size_t>(b)];
  }

  std::vector<size_t> limbIndex_;  // node → its position in setup_->limbs()
  std::vector<bool> restOverlap_;  // by pairIndex: a checked pair whose capsules overlap at rest, not tested
};

}  // namespace

std::unique_ptr<CollisionBackend> makeCapsuleBackend(std::shared_ptr<const CollisionSetup> setup) {
  return std::make_unique<CapsuleBackend>(std::move(setup));
}

}  // namespace untangle
