#include "untangle/core/repair.h"

#include <algorithm>
#include <cmath>

#include "untangle/core/detect.h"

namespace untangle {
namespace {

// w(t) of the layer: 1 over [p0, p1], smoothstep down to 0 at `from` and `to`.
double layerWeight(double t, double from, double p0, double p1, double to) {
  auto smooth = [](double u) { return u <= 0.0 ? 0.0 : u >= 1.0 ? 1.0 : u * u * (3.0 - 2.0 * u); };
  if (t < p0) return p0 > from ? smooth((t - from) / (p0 - from)) : 1.0;
  if (t > p1) return to > p1 ? smooth((to - t) / (to - p1)) : 1.0;
  return 1.0;
}

// The rotation track of `node`, created (holding the rest rotation at the clip's ends) when the
// clip has none, so that a layer on a joint the clip never animated has keys to change.
Track& rotationTrack(Clip& clip, const Skeleton& s, int node, double start, double end) {
  if (const int index = clip.findTrack(node, TrackPath::Rotation); index >= 0) return clip.tracks[static_cast<size_t>(index)];
  Track track;
  track.node = node;
  track.path = TrackPath::Rotation;
  track.interpolation = Interpolation::Linear;
  const Quat r = s.node(node).rest.rotation;
  for (double at : {start, end}) {
    if (!track.times.empty() && track.times.back() == at) continue;
    track.times.push_back(at);
    track.values.insert(track.values.end(), {r.x, r.y, r.z, r.w});
  }
  clip.tracks.push_back(std::move(track));
  return clip.tracks.back();
}

// Step 3 of repair.h on one track: keys on every frame of [from, to] (added with the track's own
// value where missing, so the curve outside the window is untouched), then every key inside the
// window turned by slerp(1, Δ, w).
void applyLayer(Track& track, const Quat& delta, const RepairWindow& w, double start, double fps) {
  std::vector<double> frames;
  const double firstFrame = start + std::ceil((w.from - start) * fps - 1e-9) / fps;
  for (double t = firstFrame; t <= w.to + 1e-9; t = start + (std::round((t - start) * fps) + 1.0) / fps)
    frames.push_back(static_cast<float>(std::min(t, w.to)));  // as the file stores times
  if (frames.empty() || frames.back() < static_cast<float>(w.to)) frames.push_back(static_cast<float>(w.to));  // the clip's end, off the grid
  for (double t : frames) {
    if (containsTime(track.times, t)) continue;
    std::vector<double> value(4);
    sampleTrack(track, t, value);
    insertKey(track, t, value);
  }
  for (size_t k = 0; k < track.times.size(); ++k) {
    const double t = track.times[k];
    if (t < w.from - 1e-9 || t > w.to + 1e-9) continue;
    const double weight = layerWeight(t, w.from, w.periodFrom, w.periodTo, w.to);
    if (weight <= 0.0) continue;
    const Quat turn = glm::slerp(Quat(1, 0, 0, 0), delta, weight);
    auto rotate = [&](std::vector<double>& v) {
      if (v.empty()) return;
      const size_t at = 4 * k;
      const Quat q = turn * quatFromXyzw(v[at], v[at + 1], v[at + 2], v[at + 3]);
      v[at] = q.x, v[at + 1] = q.y, v[at + 2] = q.z, v[at + 3] = q.w;
    };
    rotate(track.values);
    rotate(track.inTangents);  // CUBICSPLINE: the tangents turn with their key (the layer's own rate of turn is left out)
    rotate(track.outTangents);
  }
}

}  // namespace

bool RepairResult::collisionFree() const {
  return fault.empty() && std::all_of(after.begin(), after.end(), [](const auto& s) { return s.empty(); });
}

RepairResult repair(const Character& c, const Clip& clip, CollisionBackend& backend, const RepairOptions& o) {
  RepairResult r;
  r.clip = clip;
  const double start = clip.startTime(), end = clip.endTime();
  r.times = sampleTimes(start, end, o.fps, o.substeps);
  SampleDetection detected = detectSamples(c, &r.clip, r.times, backend);
  r.before = detected.perSample;
  r.after = r.before;
  if (!detected.fault.empty()) {
    r.fault = detected.fault;
    return r;
  }
  PlannerOptions planner = o.planner;
  planner.fps = o.fps;
  planner.substeps = o.substeps;
  FrameCorrector corrector(c, backend, planner);
  std::vector<std::pair<LimbPair, int>> givenUp;  // (pair, first sample) of periods without a free pose
  std::vector<std::vector<LimbPair>>& now = r.after;
  for (int round = 0; round < o.maxCorrections; ++round) {
    // The longest period not given up (ties: the earliest), as the planner chooses (section 4.1).
    const auto periods = intersectionPeriods(now);
    const IntersectionPeriod* longest = nullptr;
    for (const auto& p : periods) {
      if (std::find(givenUp.begin(), givenUp.end(), std::pair{p.pair, p.first}) != givenUp.end()) continue;
      if (!longest || p.length() > longest->length() || (p.length() == longest->length() && p.first < longest->first)) longest = &p;
    }
    if (!longest) break;
    // Its centre frame (any frame: a baked clip has a key on each, they are ours to layer over);
    // when no free pose is found there, the frames at a quarter and three quarters, then its ends.
    const int k = o.substeps;
    auto frameNear = [&](int sample) { return std::min(static_cast<int>(r.times.size()) - 1, (sample + k / 2) / k * k); };
    const int first = longest->first, last = longest->last;
    std::vector<int> tries;
    for (int sample : {(first + last) / 2, first + (last - first) / 4, last - (last - first) / 4, first, last})
      if (std::find(tries.begin(), tries.end(), frameNear(sample)) == tries.end()) tries.push_back(frameNear(sample));
    RepairWindow w;
    w.pair = longest->pair;
    w.periodFrom = r.times[static_cast<size_t>(first)];
    w.periodTo = r.times[static_cast<size_t>(last)];
    const double ease = std::max(o.minEase, o.easeFraction * (w.periodTo - w.periodFrom));
    // On frames, so that the window's ends are keys the layer leaves as they were (w = 0 there).
    w.from = std::max(start, start + std::floor((w.periodFrom - ease - start) * o.fps + 1e-9) / o.fps);
    w.to = std::min(end, start + std::ceil((w.periodTo + ease - start) * o.fps - 1e-9) / o.fps);
    Pose corrected, current;
    Correction correction;
    bool found = false;
    for (size_t i = 0; i < tries.size() && !found; ++i) {
      w.frameTime = r.times[static_cast<size_t>(tries[i])];
      correction = Correction{};
      found = corrector.correct(r.clip, w.frameTime, w.pair, corrected, correction, &clip);
    }
    samplePose(r.clip, c.skeleton, w.frameTime, current);
    std::vector<std::pair<int, Quat>> deltas;
    for (int node = 0; found && node < c.skeleton.nodeCount(); ++node) {
      const Quat a = current.rotations[static_cast<size_t>(node)], b = corrected.rotations[static_cast<size_t>(node)];
      if (angleBetween(a, b) < 1e-9) continue;
      Quat delta = glm::normalize(b * glm::conjugate(a));
      if (delta.w < 0) delta = -delta;  // the shorter way
      deltas.push_back({node, delta});
    }
    if (deltas.empty()) {
      correction.reason = found ? "the free pose found is the clip's own pose (no joint changed)"
                                : "no collision-free position among the " + std::to_string(correction.candidatesTried) + " candidates tried";
      correction.periodFrom = w.periodFrom;
      correction.periodTo = w.periodTo;
      r.failed.push_back(correction);
      givenUp.push_back({longest->pair, longest->first});
      continue;
    }
    for (const auto& [node, delta] : deltas) {
      applyLayer(rotationTrack(r.clip, c.skeleton, node, start, end), delta, w, start, o.fps);
      w.joints.push_back(node);
      w.maxAngleDeg = std::max(w.maxAngleDeg, degrees(angleBetween(Quat(1, 0, 0, 0), delta)));
    }
    r.windows.push_back(w);
    // The layer changed the motion inside its window only: detect there again.
    const auto from = std::lower_bound(r.times.begin(), r.times.end(), w.from - 1e-9);
    const auto to = std::upper_bound(from, r.times.end(), w.to + 1e-9);
    const size_t offset = static_cast<size_t>(from - r.times.begin());
    SampleDetection again = detectSamples(c, &r.clip, std::span<const double>(from, to), backend);
    for (size_t i = 0; i < again.perSample.size(); ++i) now[offset + i] = std::move(again.perSample[i]);
    if (!again.fault.empty()) {
      r.fault = again.fault;
      break;
    }
  }
  return r;
}

}  // namespace untangle
