#include "untangle/core/clip.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace untangle {
namespace {

constexpr int kMaxComponents = 4;  // rotation; weights tracks may be wider and use the heap path

void normalize4(std::span<double> q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (n > 0.0)
    for (double& c : q) c /= n;
}

double dot4(std::span<const double> a, std::span<const double> b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

// Shortest-arc slerp of unit quaternions a, b (x, y, z, w) at s ∈ [0, 1] (glTF Appendix C).
void slerp(std::span<const double> a, std::span<const double> b, double s, std::span<double> out) {
  double d = dot4(a, b);
  const double sign = d < 0.0 ? -1.0 : 1.0;
  d *= sign;
  double wa, wb;
  if (d > 1.0 - 1e-12) {  // nearly equal: the slerp weights tend to the lerp weights
    wa = 1.0 - s;
    wb = s;
  } else {
    const double theta = std::acos(std::min(d, 1.0));
    const double sinTheta = std::sin(theta);
    wa = std::sin((1.0 - s) * theta) / sinTheta;
    wb = std::sin(s * theta) / sinTheta;
  }
  for (int c = 0; c < 4; ++c) out[static_cast<size_t>(c)] = wa * a[static_cast<size_t>(c)] +
                                                            sign * wb * b[static_cast<size_t>(c)];
  normalize4(out);
}

// Index k of the segment [t_k, t_{k+1}) containing t; assumes keyCount ≥ 2 and t0 ≤ t < t_last.
int segmentOf(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  return static_cast<int>(it - times.begin()) - 1;
}

// Key value, normalized when the track holds rotations (files may store |q|² = 1.0005).
void keyValue(const Track& track, int key, std::span<double> out) {
  const auto v = track.value(key);
  std::copy(v.begin(), v.end(), out.begin());
  if (track.path == TrackPath::Rotation) normalize4(out);
}

}  // namespace

int componentCount(TrackPath path, int morphTargets) {
  switch (path) {
    case TrackPath::Rotation: return 4;
    case TrackPath::Weights: return morphTargets;
    default: return 3;
  }
}

void sampleTrack(const Track& track, double t, std::span<double> out, RotationBlend blend) {
  assert(out.size() == static_cast<size_t>(track.components) && track.keyCount() > 0);
  const int n = track.keyCount();
  const size_t c = static_cast<size_t>(track.components);
  if (n == 1 || t <= track.times.front()) return keyValue(track, 0, out);
  if (t >= track.times.back()) return keyValue(track, n - 1, out);

  const int k = segmentOf(track.times, t);
  const double t0 = track.times[static_cast<size_t>(k)];
  const double td = track.times[static_cast<size_t>(k) + 1] - t0;
  const double s = (t - t0) / td;
  const bool rotation = track.path == TrackPath::Rotation;

  switch (track.interpolation) {
    case Interpolation::Step: return keyValue(track, k, out);
    case Interpolation::Linear: {
      if (rotation) {
        double a[4], b[4];
        keyValue(track, k, a);
        keyValue(track, k + 1, b);
        if (blend == RotationBlend::Slerp) return slerp(a, b, s, out);
        const double sign = dot4(a, b) < 0.0 ? -1.0 : 1.0;
        for (size_t i = 0; i < 4; ++i) out[i] = (1.0 - s) * a[i] + s * sign * b[i];
        normalize4(out);
        return;
      }
      const auto a = track.value(k), b = track.value(k + 1);
      for (size_t i = 0; i < c; ++i) out[i] = a[i] + s * (b[i] - a[i]);
      return;
    }
    case Interpolation::CubicSpline: {
      // p(s) = (2s³−3s²+1)·v_k + td(s³−2s²+s)·b_k + (−2s³+3s²)·v_{k+1} + td(s³−s²)·a_{k+1}
      const double s2 = s * s, s3 = s2 * s;
      const double h00 = 2 * s3 - 3 * s2 + 1, h10 = td * (s3 - 2 * s2 + s);
      const double h01 = -2 * s3 + 3 * s2, h11 = td * (s3 - s2);
      const size_t i0 = static_cast<size_t>(k) * c, i1 = i0 + c;
      for (size_t i = 0; i < c; ++i)
        out[i] = h00 * track.values[i0 + i] + h10 * track.outTangents[i0 + i] +
                 h01 * track.values[i1 + i] + h11 * track.inTangents[i1 + i];
      if (rotation) normalize4(out);
      return;
    }
  }
}

void catmullRomTangent(const Track& track, int key, std::span<double> out) {
  const int n = track.keyCount();
  const size_t c = static_cast<size_t>(track.components);
  assert(out.size() == c && key >= 0 && key < n);
  if (n == 1) return std::fill(out.begin(), out.end(), 0.0);
  const int lo = std::max(key - 1, 0), hi = std::min(key + 1, n - 1);
  const auto vk = track.value(key), vlo = track.value(lo), vhi = track.value(hi);
  // Rotations: q and −q are one rotation; difference neighbours on key k's hemisphere.
  const bool rotation = track.path == TrackPath::Rotation;
  const double slo = rotation && dot4(vlo, vk) < 0.0 ? -1.0 : 1.0;
  const double shi = rotation && dot4(vhi, vk) < 0.0 ? -1.0 : 1.0;
  const double dt = track.times[static_cast<size_t>(hi)] - track.times[static_cast<size_t>(lo)];
  for (size_t i = 0; i < c; ++i) out[i] = (shi * vhi[i] - slo * vlo[i]) / dt;
}

void makeCatmullRom(Track& track) {
  const size_t c = static_cast<size_t>(track.components);
  track.interpolation = Interpolation::CubicSpline;
  track.inTangents.assign(track.values.size(), 0.0);
  for (int k = 0; k < track.keyCount(); ++k)
    catmullRomTangent(track, k, std::span(track.inTangents).subspan(static_cast<size_t>(k) * c, c));
  track.outTangents = track.inTangents;
}

double timeTolerance(double t) { return std::max(1e-6, 2.0 * std::numeric_limits<float>::epsilon() * std::abs(t)); }

double storedTime(double t) {
  float f = static_cast<float>(t);
  if (static_cast<double>(f) > t) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

int insertKey(Track& track, double time, std::span<const double> value) {
  const size_t c = static_cast<size_t>(track.components);
  assert(value.size() == c);
  const auto it = std::lower_bound(track.times.begin(), track.times.end(), time);
  assert(it == track.times.end() || *it != time);
  const int k = static_cast<int>(it - track.times.begin());
  const size_t at = static_cast<size_t>(k) * c;
  std::vector<double> v(value.begin(), value.end());
  if (track.path == TrackPath::Rotation && k > 0 && dot4(v, track.value(k - 1)) < 0.0)
    for (double& x : v) x = -x;
  track.times.insert(it, time);
  track.values.insert(track.values.begin() + static_cast<std::ptrdiff_t>(at), v.begin(), v.end());
  if (track.interpolation == Interpolation::CubicSpline) {
    std::vector<double> tangent(c);
    catmullRomTangent(track, k, tangent);
    const auto pos = static_cast<std::ptrdiff_t>(at);
    track.inTangents.insert(track.inTangents.begin() + pos, tangent.begin(), tangent.end());
    track.outTangents.insert(track.outTangents.begin() + pos, tangent.begin(), tangent.end());
  }
  return k;
}

void splitTrack(Track& track, double time) {
  const size_t c = static_cast<size_t>(track.components);
  std::vector<double> value(c);
  sampleTrack(track, time, value);
  const int n = track.keyCount();
  if (track.interpolation != Interpolation::CubicSpline || n < 2 || time <= track.times.front() || time >= track.times.back()) {
    insertKey(track, time, value);  // LINEAR or STEP: the sampled value splits the curve exactly
    if (track.interpolation == Interpolation::CubicSpline) {  // outside the keys the curve is flat
      const int k = static_cast<int>(std::lower_bound(track.times.begin(), track.times.end(), time) - track.times.begin());
      std::fill_n(track.inTangents.begin() + static_cast<std::ptrdiff_t>(k * c), c, 0.0);
      std::fill_n(track.outTangents.begin() + static_cast<std::ptrdiff_t>(k * c), c, 0.0);
    }
    return;
  }
  // d/dt of p(s) = h00·v_k + td·h10·b_k + h01·v_{k+1} + td·h11·a_{k+1}, s = (t − t_k) / td.
  const int k = segmentOf(track.times, time);
  const double t0 = track.times[static_cast<size_t>(k)], td = track.times[static_cast<size_t>(k) + 1] - t0, s = (time - t0) / td;
  const double d00 = (6 * s * s - 6 * s) / td, d10 = 3 * s * s - 4 * s + 1, d01 = (-6 * s * s + 6 * s) / td, d11 = 3 * s * s - 2 * s;
  const size_t i0 = static_cast<size_t>(k) * c, i1 = i0 + c;
  std::vector<double> p(c), slope(c);
  for (size_t i = 0; i < c; ++i) {
    p[i] = (2 * s * s * s - 3 * s * s + 1) * track.values[i0 + i] + td * (s * s * s - 2 * s * s + s) * track.outTangents[i0 + i] +
           (-2 * s * s * s + 3 * s * s) * track.values[i1 + i] + td * (s * s * s - s * s) * track.inTangents[i1 + i];
    slope[i] = d00 * track.values[i0 + i] + d10 * track.outTangents[i0 + i] + d01 * track.values[i1 + i] + d11 * track.inTangents[i1 + i];
  }
  if (track.path == TrackPath::Rotation) {  // v = p/|p|, v' = (p' − v (v·p')) / |p|
    const double length = std::sqrt(dot4(p, p));
    const double along = dot4(value, slope);
    for (size_t i = 0; i < c; ++i) slope[i] = (slope[i] - value[i] * along) / length;
  }
  const int at = insertKey(track, time, value);
  const size_t a = static_cast<size_t>(at) * c;
  const double sign = track.path == TrackPath::Rotation && dot4(track.value(at), value) < 0.0 ? -1.0 : 1.0;  // insertKey may flip the hemisphere
  for (size_t i = 0; i < c; ++i) track.inTangents[a + i] = track.outTangents[a + i] = sign * slope[i];
}

double Clip::startTime() const {
  double t = std::numeric_limits<double>::infinity();
  for (const Track& track : tracks)
    if (!track.times.empty()) t = std::min(t, track.times.front());
  return std::isinf(t) ? 0.0 : t;
}

double Clip::endTime() const {
  double t = -std::numeric_limits<double>::infinity();
  for (const Track& track : tracks)
    if (!track.times.empty()) t = std::max(t, track.times.back());
  return std::isinf(t) ? 0.0 : t;
}

std::vector<double> Clip::keyTimes() const {
  std::vector<double> times;
  for (const Track& t : tracks) times.insert(times.end(), t.times.begin(), t.times.end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  return times;
}

bool containsTime(std::span<const double> times, double t) {
  return std::any_of(times.begin(), times.end(), [&](double k) { return std::abs(k - t) < timeTolerance(t); });
}

int Clip::findTrack(int node, TrackPath path) const {
  for (size_t i = 0; i < tracks.size(); ++i)
    if (tracks[i].node == node && tracks[i].path == path) return static_cast<int>(i);
  return -1;
}

void samplePose(const Clip& clip, const Skeleton& skeleton, double t, Pose& pose, RotationBlend blend) {
  if (pose.nodeCount() != skeleton.nodeCount()) pose = Pose::rest(skeleton);
  for (int i = 0; i < skeleton.nodeCount(); ++i) {
    const Transform& rest = skeleton.node(i).rest;
    pose.rotations[static_cast<size_t>(i)] = rest.rotation;
    pose.translations[static_cast<size_t>(i)] = rest.translation;
    pose.scales[static_cast<size_t>(i)] = rest.scale;
    pose.weights[static_cast<size_t>(i)].clear();
  }
  double v[kMaxComponents];
  for (const Track& track : clip.tracks) {
    if (track.keyCount() == 0) continue;
    const size_t node = static_cast<size_t>(track.node);
    if (track.path == TrackPath::Weights) {
      pose.weights[node].resize(static_cast<size_t>(track.components));
      sampleTrack(track, t, pose.weights[node]);
      continue;
    }
    sampleTrack(track, t, std::span(v, static_cast<size_t>(track.components)), blend);
    switch (track.path) {
      case TrackPath::Rotation: pose.rotations[node] = quatFromXyzw(v[0], v[1], v[2], v[3]); break;
      case TrackPath::Translation: pose.translations[node] = Vec3(v[0], v[1], v[2]); break;
      case TrackPath::Scale: pose.scales[node] = Vec3(v[0], v[1], v[2]); break;
      case TrackPath::Weights: break;
    }
  }
}

std::vector<double> sampleTimes(double start, double end, double fps, int substeps) {
  assert(fps > 0.0 && substeps >= 1 && end >= start);
  const double rate = fps * substeps;
  // A grid time this close to the end is the end: glTF stores times as float, so a key at 0.4 s
  // lies 6e-9 s past the grid's 0.4. Never a quarter of a sample or more (times far from 0, where
  // floats are that coarse, are the caller's to refuse: cli's checkTimes does).
  const double kMerge = std::min(timeTolerance(std::abs(start) + std::abs(end)), 0.25 / rate);
  const auto count = static_cast<long long>(std::floor((end - start) * rate + 1e-9));
  std::vector<double> times;
  times.reserve(static_cast<size_t>(count) + 2);
  for (long long i = 0; i <= count; ++i) times.push_back(start + static_cast<double>(i) / rate);
  while (!times.empty() && times.back() > end - kMerge) times.pop_back();
  times.push_back(end);
  return times;
}

}  // namespace untangle
