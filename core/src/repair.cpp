#include "untangle/core/repair.h"

#include <algorithm>
#include <cmath>

#include "untangle/core/collision.h"
#include "untangle/core/detect.h"

namespace untangle {
namespace {

double smoothstep(double u) { return u <= 0.0 ? 0.0 : u >= 1.0 ? 1.0 : u * u * (3.0 - 2.0 * u); }

// w(t) of a layer: at each frame g of the period the weight it needs, eased out to 0 over `ease`
// seconds on both sides — the smallest smooth envelope over what the period needs.
struct LayerWeight {
  std::vector<std::pair<double, double>> needed;  // (frame time, weight), in the period
  double ease = 0.0;
  double operator()(double t) const {
    double w = 0.0;
    for (const auto& [at, need] : needed) w = std::max(w, need * smoothstep(1.0 - std::abs(t - at) / ease));
    return w;
  }
};

// The pose of `clip` at `t` with the layer's turns at weight `weight`.
void layeredPose(const Clip& clip, const Skeleton& s, double t, const std::vector<std::pair<int, Quat>>& deltas, double weight, Pose& pose) {
  samplePose(clip, s, t, pose);
  for (const auto& [node, delta] : deltas) {
    Quat& q = pose.rotations[static_cast<size_t>(node)];
    q = glm::normalize(glm::slerp(Quat(1, 0, 0, 0), delta, weight) * q);
  }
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
void applyLayer(Track& track, const Quat& delta, const RepairWindow& w, const LayerWeight& layerWeight, double start, double fps) {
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
    const double weight = layerWeight(t);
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

// Step 3's weights: for each frame of the period (samples first..last), the smallest of
// kLevels at which the layer frees the samples nearest that frame (1 when none does: the corrected
// frame's own weight). A layer as strong as the worst frame needs over the whole period would turn
// the joints further, for longer, than the collision asks for.
LayerWeight neededWeights(const Character& c, const Clip& clip, std::span<const double> times, int first, int last,
                          const std::vector<std::pair<int, Quat>>& deltas, double ease, CollisionBackend& backend, int substeps) {
  constexpr double kLevels[] = {0.25, 0.5, 0.75, 1.0};
  LayerWeight weight;
  weight.ease = ease;
  Pose pose;
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> pairs;
  auto freeAt = [&](double t, double level) {
    layeredPose(clip, c.skeleton, t, deltas, level, pose);
    computeWorld(c.skeleton, pose, world);
    if (!worldFault(c, world, t).empty()) return false;
    backend.setPose(world, pose);
    backend.collidingPairs(pairs);
    return pairs.empty();
  };
  const int k = substeps, lastSample = static_cast<int>(times.size()) - 1;
  for (int frame = (first + k / 2) / k * k; frame <= std::min(lastSample, (last + k / 2) / k * k); frame += k) {
    double need = 1.0;
    for (double level : kLevels) {
      bool free = true;
      for (int i = std::max(0, frame - k / 2); i <= std::min(lastSample, frame + (k - 1) / 2) && free; ++i) free = freeAt(times[static_cast<size_t>(i)], level);
      if (free) {
        need = level;
        break;
      }
    }
    weight.needed.push_back({times[static_cast<size_t>(frame)], need});
  }
  return weight;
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
    const double ease = std::max(o.minEase, o.easeFraction * (w.periodTo - w.periodFrom));
    // On frames, so that the window's ends are keys the layer leaves as they were (w = 0 there).
    // The ease runs from the period's outer frames (neededWeights), which may lie half a frame outside it.
    const double outerFrom = std::min(w.periodFrom, r.times[static_cast<size_t>(frameNear(first))]);
    const double outerTo = std::max(w.periodTo, r.times[static_cast<size_t>(frameNear(last))]);
    w.from = std::max(start, start + std::floor((outerFrom - ease - start) * o.fps + 1e-9) / o.fps);
    w.to = std::min(end, start + std::ceil((outerTo + ease - start) * o.fps - 1e-9) / o.fps);
    const auto from = std::lower_bound(r.times.begin(), r.times.end(), w.from - 1e-9);
    const auto to = std::upper_bound(from, r.times.end(), w.to + 1e-9);
    const size_t offset = static_cast<size_t>(from - r.times.begin());
    const std::span<const std::vector<LimbPair>> was(now.begin() + static_cast<std::ptrdiff_t>(offset), static_cast<size_t>(to - from));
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
        Clip layered = r.clip;
        const LayerWeight weight = neededWeights(c, r.clip, r.times, first, last, deltas, ease, backend, k);
        double strongest = 0.0;
        for (const auto& [at, need] : weight.needed) strongest = std::max(strongest, need);
        for (const auto& [node, delta] : deltas) {
          applyLayer(rotationTrack(layered, c.skeleton, node, start, end), delta, layer, weight, start, o.fps);
          layer.joints.push_back(node);
          layer.maxAngleDeg = std::max(layer.maxAngleDeg, strongest * degrees(angleBetween(Quat(1, 0, 0, 0), delta)));
        }
        // The layer changed the motion inside its window only: detect there again. A layer that
        // frees its frame but collides as often in its window (the eased motion around the
        // frame runs into something else) is not kept.
        SampleDetection again = detectSamples(c, &layered, std::span<const double>(from, to), backend);
        if (!again.fault.empty()) {
          r.fault = again.fault;
          break;
        }
        if (collisionCount(again.perSample) >= collisionCount(was)) {
          correction.reason = "the layer over the window collides as often as the clip did";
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
