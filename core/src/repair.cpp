#include "untangle/core/repair.h"

#include <algorithm>
#include <cmath>

#include "untangle/core/collision.h"
#include "untangle/core/detect.h"
#include "untangle/core/motion_quality.h"

namespace untangle {
namespace {

// w(t) of the layer: 1 over [p0, p1], smoothstep down to 0 at `from` and `to` (one smooth bump:
// a layer whose strength varied from frame to frame would kink where it changes, and a kink is an
// acceleration spike).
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
    const double weight = layerWeight(t, w.from, w.plateauFrom, w.plateauTo, w.to);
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

// The easing time on each side of a layer turning a joint by up to `turnDeg`: at least minEase
// and easeFraction of the period, and long enough that the layer's own angular acceleration stays
// within half the clip's peak (`originalPeak`, rad/s²), so the repaired clip's peak stays within
// about 1.5× the original's. Keyed on frames and played linearly between them, a smoothstep over
// T seconds changes the turn rate by up to 6·Δ/T² × (1/fps) at each key, which detection at
// `substeps` per frame sees as 6·Δ·substeps/T²; never more than maxEase.
double easeFor(double turnDeg, double periodLength, double originalPeak, const RepairOptions& o) {
  const double byPeak = originalPeak > 0.0 ? std::sqrt(6.0 * radians(turnDeg) * o.substeps / (0.5 * originalPeak)) : o.maxEase;
  return std::min(o.maxEase, std::max({o.minEase, o.easeFraction * periodLength, byPeak}));
}

// True when no joint without limits that `layer` turns is, at any key in its window, further
// than maxFreeTurn from `original`: the corrected frame's bound holds there by construction, but
// layers overlap elsewhere and their turns add up.
bool withinTurn(const Character& c, const Clip& original, const Clip& layered, const RepairWindow& layer, const RepairOptions& o) {
  Pose a, b;
  for (int node : layer.joints) {
    if (!c.limits[static_cast<size_t>(node)].isFree()) continue;
    const Track& track = layered.tracks[static_cast<size_t>(layered.findTrack(node, TrackPath::Rotation))];
    for (double t : track.times) {
      if (t < layer.from - 1e-9 || t > layer.to + 1e-9) continue;
      samplePose(original, c.skeleton, t, a);
      samplePose(layered, c.skeleton, t, b);
      if (angleBetween(a.rotations[static_cast<size_t>(node)], b.rotations[static_cast<size_t>(node)]) > o.planner.maxFreeTurn + radians(0.01)) return false;
    }
  }
  return true;
}

// Per joint that differs, the turn Δ = b · a⁻¹ (in the parent's frame, the shorter way).
std::vector<std::pair<int, Quat>> turnsBetween(const Pose& a, const Pose& b) {
  std::vector<std::pair<int, Quat>> turns;
  for (size_t node = 0; node < a.rotations.size(); ++node) {
    if (angleBetween(a.rotations[node], b.rotations[node]) < 1e-9) continue;
    Quat delta = glm::normalize(b.rotations[node] * glm::conjugate(a.rotations[node]));
    if (delta.w < 0) delta = -delta;
    turns.push_back({static_cast<int>(node), delta});
  }
  return turns;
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
  // Two searches: the paper's candidate planes first, then rings around the limb's own end point
  // (PlannerOptions::coneRings), which hold the small turns a baked pose often needs.
  FrameCorrector paper(c, backend, planner);
  planner.coneRings = o.coneRings;
  FrameCorrector fine(c, backend, planner);
  std::vector<std::pair<LimbPair, int>> givenUp;  // (pair, first sample) of periods without a free pose
  std::vector<std::vector<LimbPair>>& now = r.after;
  const double originalPeak = motionFigures(c.skeleton, clip, o.fps, o.substeps).peakAccel;
  for (int round = 0; round < o.maxCorrections && r.fault.empty(); ++round) {
    // The longest period not given up (ties: the earliest), as the planner chooses (section 4.1).
    const auto periods = intersectionPeriods(now);
    const IntersectionPeriod* longest = nullptr;
    for (const auto& p : periods) {
      if (std::find(givenUp.begin(), givenUp.end(), std::pair{p.pair, p.first}) != givenUp.end()) continue;
      if (!longest || p.length() > longest->length() || (p.length() == longest->length() && p.first < longest->first)) longest = &p;
    }
    if (!longest) break;
    // Its centre frame (any frame: a baked clip has a key on each, they are ours to layer over);
    // when no layer from there frees the window better, the frames at a quarter and three
    // quarters, then its ends; each with the paper's search, then the fine one.
    const int k = o.substeps;
    auto frameNear = [&](int sample) { return std::min(static_cast<int>(r.times.size()) - 1, (sample + k / 2) / k * k); };
    const int first = longest->first, last = longest->last;
    std::vector<int> tries;
    for (int sample : {(first + last) / 2, first + (last - first) / 4, last - (last - first) / 4, first, last})
      if (std::find(tries.begin(), tries.end(), frameNear(sample)) == tries.end()) tries.push_back(frameNear(sample));
    // Then the period's own samples between frames: a fast limb can pass through another between
    // two free keys. A layer as strong on both keys around t turns the motion at t by exactly its
    // Δ (slerp(Δa, Δb, u) = Δ slerp(a, b, u)), so a pose found at t holds there.
    for (int sample : {(first + last) / 2, first, last})
      if (std::find(tries.begin(), tries.end(), sample) == tries.end()) tries.push_back(sample);
    RepairWindow w;
    w.pair = longest->pair;
    w.periodFrom = r.times[static_cast<size_t>(first)];
    w.periodTo = r.times[static_cast<size_t>(last)];
    // Full strength from the frame at or before the period to the frame at or after it (a period
    // between two frames needs both keys turned alike), on frames so that the window's ends are
    // keys the layer leaves as they were (w = 0 there).
    auto onFrame = [&](double t, bool up) {
      const double f = (t - start) * o.fps;
      return std::clamp(start + (up ? std::ceil(f - 1e-9) : std::floor(f + 1e-9)) / o.fps, start, end);
    };
    w.plateauFrom = onFrame(w.periodFrom, false);
    w.plateauTo = onFrame(w.periodTo, true);
    Correction correction;
    bool accepted = false;
    for (FrameCorrector* corrector : {&paper, &fine}) {
      for (size_t i = 0; i < tries.size() && !accepted && r.fault.empty(); ++i) {
        RepairWindow layer = w;
        layer.frameTime = r.times[static_cast<size_t>(tries[i])];
        correction = Correction{};
        Pose corrected, current;
        const bool found = corrector->correct(r.clip, layer.frameTime, layer.pair, corrected, correction, &clip);
        samplePose(r.clip, c.skeleton, layer.frameTime, current);
        const auto deltas = found ? turnsBetween(current, corrected) : std::vector<std::pair<int, Quat>>{};
        if (deltas.empty()) {
          correction.reason = found ? "the free pose found is the clip's own pose (no joint changed)"
                                    : "no collision-free position among the " + std::to_string(correction.candidatesTried) + " candidates tried";
          continue;
        }
        for (const auto& [node, delta] : deltas) layer.maxAngleDeg = std::max(layer.maxAngleDeg, degrees(angleBetween(Quat(1, 0, 0, 0), delta)));
        const double ease = easeFor(layer.maxAngleDeg, w.periodTo - w.periodFrom, originalPeak, o);
        layer.from = onFrame(layer.plateauFrom - ease, false);
        layer.to = onFrame(layer.plateauTo + ease, true);
        // The layer changed the motion inside its window only: detect there again. A layer that
        // frees its frame but collides as often in its window (the eased motion around the
        // frame runs into something else) is not kept; one that does as well at a fraction of
        // the turn found (the candidates are a coarse grid) is kept at that fraction.
        for (const auto& [node, delta] : deltas) layer.joints.push_back(node);
        const auto from = std::lower_bound(r.times.begin(), r.times.end(), layer.from - 1e-9);
        const auto to = std::upper_bound(from, r.times.end(), layer.to + 1e-9);
        const size_t offset = static_cast<size_t>(from - r.times.begin());
        const std::span<const std::vector<LimbPair>> was(now.begin() + static_cast<std::ptrdiff_t>(offset), static_cast<size_t>(to - from));
        Clip layered;
        SampleDetection again;
        for (double strength : {1.0, 0.25, 0.5, 0.75}) {
          Clip trial = r.clip;
          for (const auto& [node, delta] : deltas)
            applyLayer(rotationTrack(trial, c.skeleton, node, start, end), glm::slerp(Quat(1, 0, 0, 0), delta, strength), layer, start, o.fps);
          SampleDetection d = detectSamples(c, &trial, std::span<const double>(from, to), backend);
          if (!d.fault.empty() && strength == 1.0) r.fault = d.fault;
          if (!d.fault.empty() || (strength < 1.0 && collisionCount(d.perSample) > collisionCount(again.perSample))) continue;
          layered = std::move(trial);
          again = std::move(d);
          if (strength < 1.0) {
            layer.maxAngleDeg *= strength;
            break;
          }
          if (collisionCount(again.perSample) >= collisionCount(was)) break;
        }
        if (!r.fault.empty()) break;
        if (collisionCount(again.perSample) >= collisionCount(was)) {
          correction.reason = "the layer over the window collides as often as the clip did";
          continue;
        }
        if (!withinTurn(c, clip, layered, layer, o)) {
          correction.reason = "with the layers before it, the layer turns a joint more than the largest turn allowed";
          continue;
        }
        for (size_t j = 0; j < again.perSample.size(); ++j) now[offset + j] = std::move(again.perSample[j]);
        r.clip = std::move(layered);
        r.windows.push_back(layer);
        accepted = true;
      }
    }
    if (!accepted && r.fault.empty()) {
      correction.periodFrom = w.periodFrom;
      correction.periodTo = w.periodTo;
      r.failed.push_back(correction);
      givenUp.push_back({longest->pair, longest->first});
    }
  }
  return r;
}

}  // namespace untangle
