#include "untangle/core/motion_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace untangle {

MotionDeviation deviation(const Character& c, const Clip& plain, const Clip& solved, std::span<const double> times) {
  MotionDeviation d;
  const LimbTree tree = c.limbTree();
  double sumAngle = 0.0;
  long long count = 0;
  Pose a, b;
  std::vector<Mat4> wa(static_cast<size_t>(c.skeleton.nodeCount())), wb(wa.size());
  for (double t : times) {
    samplePose(plain, c.skeleton, t, a);
    samplePose(solved, c.skeleton, t, b);
    computeWorld(c.skeleton, a, wa);
    computeWorld(c.skeleton, b, wb);
    for (int limb : tree.limbs()) {
      const size_t l = static_cast<size_t>(limb);
      const double angle = degrees(angleBetween(a.rotations[l], b.rotations[l]));
      d.maxAngleDeg = std::max(d.maxAngleDeg, angle);
      sumAngle += angle;
      ++count;
      d.maxDisplacement = std::max(d.maxDisplacement, glm::length(Vec3(wa[l][3]) - Vec3(wb[l][3])));
    }
  }
  d.meanAngleDeg = count ? sumAngle / static_cast<double>(count) : 0.0;
  return d;
}

namespace {

// The rotation vector of a unit quaternion (the shorter way round).
Vec3 logMap(Quat q) {
  if (q.w < 0) q = -q;
  const Vec3 v(q.x, q.y, q.z);
  const double s = glm::length(v);
  if (s < 1e-12) return 2.0 * v;
  return 2.0 * std::atan2(s, q.w) * v / s;
}

Quat sampleRotation(const Track& track, double t) {
  double v[4];
  sampleTrack(track, t, v);
  return glm::normalize(quatFromXyzw(v[0], v[1], v[2], v[3]));
}

}  // namespace

MotionFigures motionFigures(const Skeleton& skeleton, const Clip& clip, double fps, int substeps, const Clip* reference) {
  double t0 = std::numeric_limits<double>::infinity(), t1 = -t0;
  for (const Track& track : clip.tracks) {
    if (track.path != TrackPath::Rotation || track.times.empty()) continue;
    t0 = std::min(t0, track.times.front());
    t1 = std::max(t1, track.times.back());
  }
  if (t0 > t1) return motionFiguresAt(skeleton, clip, {}, reference);
  const long long n = std::llround((t1 - t0) * fps * substeps);
  const double dt = n ? (t1 - t0) / static_cast<double>(n) : 1.0;
  std::vector<double> times(static_cast<size_t>(n + 1));
  for (long long j = 0; j <= n; ++j) times[static_cast<size_t>(j)] = t0 + static_cast<double>(j) * dt;
  return motionFiguresAt(skeleton, clip, times, reference);
}

MotionFigures motionFiguresAt(const Skeleton& skeleton, const Clip& clip, std::span<const double> times, const Clip* reference) {
  MotionFigures f;
  std::vector<const Track*> tracks;
  std::set<long long> keys;
  for (const Track& track : clip.tracks) {
    if (track.path != TrackPath::Rotation || track.times.empty()) continue;
    tracks.push_back(&track);
    for (double t : track.times) keys.insert(std::llround(t * 1e6));
  }
  f.keys = static_cast<int>(keys.size());
  if (tracks.empty() || times.empty()) return f;
  // Each interval's own length (a planner's samples end on the clip's end, off the grid), so the
  // angular velocity over [t_j, t_j+1] and its change over the half intervals around t_j+1.
  std::vector<Quat> q(times.size());
  std::vector<Vec3> w(times.size() - 1);
  for (const Track* track : tracks) {
    for (size_t j = 0; j < times.size(); ++j) q[j] = sampleRotation(*track, times[j]);
    for (size_t j = 0; j + 1 < q.size(); ++j) w[j] = logMap(glm::conjugate(q[j]) * q[j + 1]) / std::max(times[j + 1] - times[j], 1e-12);
    for (size_t j = 0; j + 1 < w.size(); ++j) {
      const double dt = std::max(0.5 * (times[j + 2] - times[j]), 1e-12);
      const double a = glm::length(w[j + 1] - w[j]) / dt;
      f.effort += a * a * dt;
      f.peakAccel = std::max(f.peakAccel, a);
    }
  }
  if (!reference) return f;
  std::set<int> nodes;
  for (const Clip* c : {&clip, reference})
    for (const Track& track : c->tracks)
      if (track.path == TrackPath::Rotation && !track.times.empty()) nodes.insert(track.node);
  double sum = 0.0;
  long long count = 0;
  for (int node : nodes) {
    const int a = clip.findTrack(node, TrackPath::Rotation), b = reference->findTrack(node, TrackPath::Rotation);
    const Quat rest = glm::normalize(skeleton.node(node).rest.rotation);
    for (double t : times) {
      const Quat qa = a >= 0 ? sampleRotation(clip.tracks[static_cast<size_t>(a)], t) : rest;
      const Quat qb = b >= 0 ? sampleRotation(reference->tracks[static_cast<size_t>(b)], t) : rest;
      const double d = degrees(2.0 * std::acos(std::min(1.0, std::abs(glm::dot(qa, qb)))));
      f.deviationMaxDeg = std::max(f.deviationMaxDeg, d);
      sum += d;
      ++count;
    }
  }
  f.deviationMeanDeg = count ? sum / static_cast<double>(count) : 0.0;
  return f;
}

}  // namespace untangle
