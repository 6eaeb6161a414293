#include "untangle/core/repair.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "untangle/core/collision.h"
#include "untangle/core/detect.h"
#include "untangle/core/motion_quality.h"

namespace untangle {
namespace {

// w(t) of the layer: 1 over its plateau, smoothstep down to 0 `ease` seconds before and after it
// (one smooth bump: a layer whose strength varied from frame to frame would kink where it
// changes, and a kink is an acceleration spike). Near the clip's ends the window is cut, not the
// ease: the bump keeps its shape, and the clip's first or last key turns with it.
// On a looping clip the bump repeats every w.loop seconds: a key at t turns as one at t ± loop.
double layerWeight(double t, const RepairWindow& w) {
  auto smooth = [](double u) { return u <= 0.0 ? 0.0 : u >= 1.0 ? 1.0 : u * u * (3.0 - 2.0 * u); };
  auto bump = [&](double at) {
    if (at < w.plateauFrom) return smooth((at - (w.plateauFrom - w.ease)) / w.ease);
    if (at > w.plateauTo) return smooth(((w.plateauTo + w.ease) - at) / w.ease);
    return 1.0;
  };
  return w.loop > 0.0 ? std::max({bump(t), bump(t + w.loop), bump(t - w.loop)}) : bump(t);
}

// The parts of the clip's key range [start, end] the window covers: [from, to] itself, and on a
// looping clip shifted by a loop either way (a window reaching past an end continues at the other;
// it is shorter than the loop, so two parts at most), in order.
std::vector<std::pair<double, double>> spans(const RepairWindow& w, double start, double end) {
  std::vector<std::pair<double, double>> out;
  for (const double shift : {w.loop, 0.0, -w.loop}) {
    if (shift != 0.0 && w.loop == 0.0) continue;
    const double from = std::max(w.from - shift, start), to = std::min(w.to - shift, end);
    if (from <= to + 1e-9) out.push_back({from, to});
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool inWindow(double t, const RepairWindow& w, double start, double end) {
  for (const auto& [from, to] : spans(w, start, end))
    if (t >= from - 1e-9 && t <= to + 1e-9) return true;
  return false;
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

// Step 3 of repair.h on one track: keys on every frame of [from, to] (added by splitTrack where
// missing, so the curve outside the window plays as before — a CUBICSPLINE rotation to second
// order), then every key inside the window turned by slerp(1, Δ, w).
void applyLayer(Track& track, const Quat& delta, const RepairWindow& w, double start, double end, double fps) {
  std::vector<double> frames;
  for (const auto& [from, to] : spans(w, start, end)) {
    const double firstFrame = start + std::ceil((from - start) * fps - 1e-9) / fps;
    for (double t = firstFrame; t <= to + 1e-9; t = start + (std::round((t - start) * fps) + 1.0) / fps)
      frames.push_back(static_cast<float>(std::min(t, to)));  // as the file stores times
    if (frames.empty() || frames.back() < static_cast<float>(to)) frames.push_back(static_cast<float>(to));  // the clip's end, off the grid
  }
  for (double t : frames) {
    if (!containsTime(track.times, t)) splitTrack(track, t);
  }
  for (size_t k = 0; k < track.times.size(); ++k) {
    const double t = track.times[k];
    if (!inWindow(t, w, start, end)) continue;
    const double weight = layerWeight(t, w);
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

// True when none of `joints` without limits is, at any of its keys in [from, to], further than
// maxFreeTurn from `original`: the corrected frame's bound holds there by construction, but
// layers overlap elsewhere and their turns add up.
bool withinTurn(const Character& c, const Clip& original, const Clip& layered, std::span<const int> joints, const RepairWindow& w,
                const RepairOptions& o) {
  const double start = original.startTime(), end = original.endTime();
  Pose a, b;
  for (int node : joints) {
    if (!c.limits[static_cast<size_t>(node)].isFree()) continue;
    const int index = layered.findTrack(node, TrackPath::Rotation);
    if (index < 0) continue;
    for (double t : layered.tracks[static_cast<size_t>(index)].times) {
      if (!inWindow(t, w, start, end)) continue;
      samplePose(original, c.skeleton, t, a);
      samplePose(layered, c.skeleton, t, b);
      if (angleBetween(a.rotations[static_cast<size_t>(node)], b.rotations[static_cast<size_t>(node)]) > o.planner.maxFreeTurn) return false;
    }
  }
  return true;
}

// The clip's length when every rotation track plays the same rotation at the first and last key
// (a cycle: walk, run, idle), else 0.
double loopLength(const Clip& clip) {
  const double start = clip.startTime(), end = clip.endTime();
  bool any = false;
  for (const Track& track : clip.tracks) {
    if (track.path != TrackPath::Rotation) continue;
    double a[4], b[4];
    sampleTrack(track, start, a);
    sampleTrack(track, end, b);
    if (angleBetween(quatFromXyzw(a[0], a[1], a[2], a[3]), quatFromXyzw(b[0], b[1], b[2], b[3])) > 1e-5) return 0.0;
    any = true;
  }
  return any && end > start ? end - start : 0.0;
}

}  // namespace

bool RepairResult::collisionFree() const {
  return fault.empty() && std::all_of(after.begin(), after.end(), [](const auto& s) { return s.empty(); });
}

namespace {

// The options of the repair's searches (FrameCorrector). Two searches: the paper's candidate
// planes first, then `coneRings` rings around the limb's own end point (PlannerOptions::coneRings),
// which hold the small turns a baked pose often needs.
PlannerOptions plannerOptions(const RepairOptions& o, int coneRings) {
  PlannerOptions p = o.planner;
  p.maxFreeTurn -= radians(0.001);  // inside the bound: withinTurn checks the layered clip against it
  p.fps = o.fps;
  p.substeps = o.substeps;
  p.coneRings = coneRings;
  return p;
}

void reportProgress(const RepairOptions& o, const RepairResult& r, RepairProgress::Step step) {
  if (o.progress) o.progress({step, static_cast<int>(r.windows.size()), collisionCount(r.after), collisionCount(r.before)});
}

// Steps 2–4 of repair.h for one clip.
class Repairer {
 public:
  Repairer(const Character& c, const Clip& clip, CollisionBackend& backend, const RepairOptions& o)
      : c_(c), clip_(clip), backend_(backend), o_(o), start_(clip.startTime()), end_(clip.endTime()),
        paper_(c, backend, plannerOptions(o, 0)), fine_(c, backend, plannerOptions(o, o.coneRings)),
        originalPeak_(motionFigures(c.skeleton, clip, o.fps, o.substeps).peakAccel), loop_(loopLength(clip)) {}

  void run(RepairResult& r);
  /// From now on step 2 frees the whole pose at once, not the period's pair alone first (see repairPeriod).
  void wholePoses() { onePairFirst_ = false; }

 private:
  // The frame at or before (up: after) t, in the clip's key range; on a looping clip a time past
  // an end is one on the frames of the other end, a loop away (the loop need not be whole frames).
  double onFrame(double t, bool up) const {
    auto frame = [&](double x) {
      const double f = (x - start_) * o_.fps;
      return std::clamp(start_ + (up ? std::ceil(f - 1e-9) : std::floor(f + 1e-9)) / o_.fps, start_, end_);
    };
    if (loop_ > 0.0 && t > end_ + 1e-9) return frame(t - loop_) + loop_;
    if (loop_ > 0.0 && t < start_ - 1e-9) return frame(t + loop_) - loop_;
    return frame(t);
  }
  // w.from and w.to from its plateau and ease, on frames. On a looping clip the window stays
  // shorter than the loop (the ease shortened to fit), so that it never meets itself; a plateau
  // that leaves no room covers the whole clip.
  void setEdges(RepairWindow& w) const {
    w.loop = loop_;
    if (loop_ > 0.0) {
      const double room = 0.5 * (loop_ - (w.plateauTo - w.plateauFrom) - 2.0 / o_.fps);
      if (room < 1.0 / o_.fps) {
        w.plateauFrom = start_, w.plateauTo = end_, w.loop = 0.0;
      } else {
        w.ease = std::min(w.ease, room);
      }
    }
    w.from = onFrame(w.plateauFrom - w.ease, false);
    w.to = onFrame(w.plateauTo + w.ease, true);
  }
  // Intersection periods of r.after; on a looping clip, a period that reaches its end and one of
  // the same pair from its start are one, across the seam (its last sample plays sample 0 again):
  // `last` then counts on past the final sample (timeAt).
  std::vector<IntersectionPeriod> periodsOf(const RepairResult& r) const {
    std::vector<IntersectionPeriod> periods = intersectionPeriods(r.after);
    if (loop_ == 0.0) return periods;
    const int final = static_cast<int>(r.times.size()) - 1;
    for (IntersectionPeriod& p : periods) {
      if (p.last != final) continue;
      for (IntersectionPeriod& q : periods)
        if (&q != &p && q.pair == p.pair && q.first == 0 && q.last < p.first) {
          p.last = final + q.last;
          q.first = -1;
        }
    }
    std::erase_if(periods, [](const IntersectionPeriod& p) { return p.first < 0; });
    return periods;
  }
  // The time of sample `u` of periodsOf: past the final sample, one loop on.
  double timeAt(const RepairResult& r, int u) const {
    const int final = static_cast<int>(r.times.size()) - 1;
    return u <= final ? r.times[static_cast<size_t>(u)] : r.times[static_cast<size_t>(u - final)] + loop_;
  }
  // Samples of r by index, with what detection needs of them.
  struct Selection {
    std::vector<size_t> indices;
    std::vector<double> times;
    std::vector<std::vector<LimbPair>> before;  // as given
    long long collisions = 0;                   // now (r.after)
  };
  static Selection select(const RepairResult& r, std::vector<size_t> indices) {
    Selection s;
    for (size_t i : indices) {
      s.times.push_back(r.times[i]);
      s.before.push_back(r.before[i]);
      s.collisions += static_cast<long long>(r.after[i].size());
    }
    s.indices = std::move(indices);
    return s;
  }
  // The indices of the samples (r.times) inside w, in order.
  std::vector<size_t> samplesIn(const RepairWindow& w, std::span<const double> times) const {
    std::vector<size_t> out;
    for (const auto& [from, to] : spans(w, start_, end_))
      for (auto at = std::lower_bound(times.begin(), times.end(), from - 1e-9); at != times.end() && *at <= to + 1e-9; ++at)
        out.push_back(static_cast<size_t>(at - times.begin()));
    return out;
  }
  std::vector<int> tryFrames(const IntersectionPeriod& period, int lastSample) const;
  bool repairPeriod(const IntersectionPeriod& period, RepairResult& r, Correction& correction);
  bool layer(RepairWindow w, const std::vector<std::pair<int, Quat>>& deltas, RepairResult& r, std::string& reason);
  bool layered(const Clip& clip, const RepairWindow& w, const std::vector<std::pair<int, Quat>>& deltas, double strength,
               std::span<const double> samples, std::span<const std::vector<LimbPair>> before, long long limit, Clip& out, SampleDetection& d);
  double peakAfter(const Clip& layered) const { return motionFigures(c_.skeleton, layered, o_.fps, o_.substeps).peakAccel; }
  Clip withLayer(const Clip& clip, const RepairWindow& w, const std::vector<std::pair<int, Quat>>& deltas, double strength) const;
  bool detectWindow(const Clip& clip, std::span<const double> samples, std::span<const std::vector<LimbPair>> before, long long limit,
                    SampleDetection& d);
  using LayerTurns = std::vector<std::vector<std::pair<int, Quat>>>;
  Clip rebuilt(const std::vector<RepairWindow>& windows, const LayerTurns& turns) const;
  bool tryTurns(RepairResult& r, size_t layer, LayerTurns turns, double& peak, const RepairWindow* narrower = nullptr);
  void prune(RepairResult& r);
  /// perDegreeSecond: 1 / (the clip's length × its rotation channels), a turn's weight in the mean deviation
  bool simplifyLayer(RepairResult& r, size_t layer, double perDegreeSecond, double& peak);

  const Character& c_;
  const Clip& clip_;
  CollisionBackend& backend_;
  const RepairOptions& o_;
  bool onePairFirst_ = true;
  const double start_, end_;
  FrameCorrector paper_, fine_;
  const double originalPeak_;
  const double loop_;  // the clip's length when it loops (loopLength), else 0
  LayerTurns turns_;  // per kept layer (r.windows), its turns at the strength kept
};

// Where to look for a free pose: the period's centre frame (any frame: a baked clip has a key on
// each, they are ours to layer over), then the frames at a quarter and three quarters, its ends,
// and then its own samples between frames — a fast limb can pass through another between two
// free keys, and a layer as strong on both keys around t turns the motion at t by exactly its Δ
// (slerp(Δa, Δb, u) = Δ slerp(a, b, u)), so a pose found at t holds there.
std::vector<int> Repairer::tryFrames(const IntersectionPeriod& period, int lastSample) const {
  const int k = o_.substeps;
  auto frameNear = [&](int sample) { return std::min(lastSample, (sample + k / 2) / k * k); };
  auto real = [&](int sample) { return sample <= lastSample ? sample : sample - lastSample; };  // across a loop's seam
  const int first = period.first, last = period.last;
  std::vector<int> tries;
  auto add = [&](int sample) {
    if (std::find(tries.begin(), tries.end(), sample) == tries.end()) tries.push_back(sample);
  };
  for (int sample : {(first + last) / 2, first + (last - first) / 4, last - (last - first) / 4, first, last}) add(frameNear(real(sample)));
  for (int sample : {(first + last) / 2, first, last}) add(real(sample));
  return tries;
}

// Steps 2–4 on one period: the first layer from tryFrames × {paper's search, fine search} that is
// kept. False (with the last reason in `correction`) when none is.
bool Repairer::repairPeriod(const IntersectionPeriod& period, RepairResult& r, Correction& correction) {
  RepairWindow w;
  w.pair = period.pair;
  w.periodFrom = timeAt(r, period.first);
  w.periodTo = timeAt(r, period.last);
  // Full strength from the frame at or before the period to the frame at or after it.
  w.plateauFrom = onFrame(w.periodFrom, false);
  w.plateauTo = onFrame(w.periodTo, true);
  struct Search {
    FrameCorrector* corrector;
    bool tolerant;  // the other pairs colliding around the frame may stay (FrameCorrector::correct)
  };
  const int lastSample = static_cast<int>(r.times.size()) - 1;
  // onePairFirst_: the period's pair alone first (the other contacts around the frame may stay,
  // later layers take them): freeing every pair of a baked pose at once takes larger turns
  // (measured on the Fox's Walk: a mean deviation of 1.4° instead of 2.3°). Then, where that layer
  // is not kept, the whole pose freed at once, by the paper's candidates and by the fine ones.
  const std::vector<Search> searches = onePairFirst_ ? std::vector<Search>{{&fine_, true}, {&paper_, false}, {&fine_, false}}
                                                     : std::vector<Search>{{&paper_, false}, {&fine_, false}};
  for (const Search search : searches) {
    for (int sample : tryFrames(period, lastSample)) {
      w.frameTime = r.times[static_cast<size_t>(sample)];
      std::vector<LimbPair> tolerated;
      for (int i = std::max(0, sample - o_.substeps); search.tolerant && i <= std::min(lastSample, sample + o_.substeps); ++i)
        for (const LimbPair& p : r.after[static_cast<size_t>(i)])
          if (p != w.pair && std::find(tolerated.begin(), tolerated.end(), p) == tolerated.end()) tolerated.push_back(p);
      if (search.tolerant && tolerated.empty()) continue;  // the fine search again
      correction = Correction{};
      Pose corrected, current;
      const FrameCorrector::Context context{.turnReference = &clip_, .tolerated = tolerated, .asLayer = onePairFirst_};
      const bool found = search.corrector->correct(r.clip, w.frameTime, w.pair, corrected, correction, context);
      samplePose(r.clip, c_.skeleton, w.frameTime, current);
      const auto deltas = found ? turnsBetween(current, corrected) : std::vector<std::pair<int, Quat>>{};
      if (deltas.empty()) {
        correction.reason = found ? "the free pose found is the clip's own pose (no joint changed)"
                                  : "no collision-free position among the " + std::to_string(correction.candidatesTried) + " candidates tried";
        continue;
      }
      if (layer(w, deltas, r, correction.reason)) return true;
      if (!r.fault.empty()) return false;
    }
  }
  return false;
}

// `clip` with the layer at `strength` in `out`, detected at `samples` (its window) into d.perSample;
// false as detectWindow.
bool Repairer::layered(const Clip& clip, const RepairWindow& w, const std::vector<std::pair<int, Quat>>& deltas, double strength,
                       std::span<const double> samples, std::span<const std::vector<LimbPair>> before, long long limit, Clip& out,
                       SampleDetection& d) {
  out = withLayer(clip, w, deltas, strength);
  return detectWindow(out, samples, before, limit, d);
}

Clip Repairer::withLayer(const Clip& clip, const RepairWindow& w, const std::vector<std::pair<int, Quat>>& deltas, double strength) const {
  Clip out = clip;
  for (const auto& [node, delta] : deltas)
    applyLayer(rotationTrack(out, c_.skeleton, node, start_, end_), glm::slerp(Quat(1, 0, 0, 0), delta, strength), w, start_, end_, o_.fps);
  return out;
}

// `clip` detected at `samples` into d.perSample (one per sample, in order); stops (false) once it
// collides there more than `limit` times, or at a faulty pose (d.fault). The samples that collided
// in the original clip (`before`, one per sample) go first: where a try fails, it fails there.
bool Repairer::detectWindow(const Clip& clip, std::span<const double> samples, std::span<const std::vector<LimbPair>> before, long long limit,
                            SampleDetection& d) {
  std::vector<size_t> order(samples.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_partition(order.begin(), order.end(), [&](size_t i) { return !before[i].empty(); });
  d = SampleDetection{};
  d.perSample.resize(samples.size());
  long long count = 0;
  for (size_t i : order) {
    SampleDetection one = detectSamples(c_, &clip, samples.subspan(i, 1), backend_);
    if (!one.fault.empty()) {
      d.fault = one.fault;
      return false;
    }
    count += static_cast<long long>(one.perSample[0].size());
    if (count > limit) return false;
    d.perSample[i] = std::move(one.perSample[0]);
  }
  return true;
}

// Step 3 and 4 for the turns `deltas` found at w.frameTime: the layer at full strength, then at
// 1/4, 1/2 or 3/4 of it when that frees its window as well (the candidates are a coarse grid);
// eased over easeFor's time, doubled (up to maxEase) while the clip's peak angular acceleration
// would exceed 1.5× the original's. Kept (r.clip, r.after, r.windows updated) only when its
// window then collides less than before, and no joint without limits ends further than
// maxFreeTurn from the original (the corrected frame's bound holds by construction; elsewhere
// layers overlap and their turns add up).
bool Repairer::layer(RepairWindow w, const std::vector<std::pair<int, Quat>>& deltas, RepairResult& r, std::string& reason) {
  double turn = 0.0;
  for (const auto& [node, delta] : deltas) {
    turn = std::max(turn, angleBetween(Quat(1, 0, 0, 0), delta));
    w.joints.push_back(node);
  }
  // Keyed on frames and played linearly between them, a smoothstep over T seconds changes the turn
  // rate by up to 6·Δ/T² × (1/fps) at each key, which sampling at `substeps` per frame sees as an
  // acceleration of 6·Δ·substeps/T²: T keeps that within half the original's peak.
  const double byPeak = originalPeak_ > 0.0 ? std::sqrt(6.0 * turn * o_.substeps / (0.5 * originalPeak_)) : o_.maxEase;
  double ease = std::min(o_.maxEase, std::max(o_.minEase, byPeak));
  for (;; ease = std::min(o_.maxEase, 2.0 * ease)) {
    w.ease = ease;
    setEdges(w);
    const Selection window = select(r, samplesIn(w, r.times));
    const std::vector<size_t>& inside = window.indices;
    const std::vector<double>& samples = window.times;
    const auto& before = window.before;
    const long long was = window.collisions;
    // An ease too short even for the gentlest strength tried: the next, before any detection.
    if (ease < o_.maxEase && peakAfter(withLayer(r.clip, w, deltas, 0.25)) > 1.5 * originalPeak_) continue;
    // Full strength, then a binary search over 1/2, then 1/4 or 3/4.
    Clip best;
    SampleDetection again;
    double strength = 1.0;
    auto build = [&](double s, long long limit, Clip& out, SampleDetection& d) { return layered(r.clip, w, deltas, s, samples, before, limit, out, d); };
    if (!build(1.0, was - 1, best, again)) {
      r.fault = again.fault;
      if (r.fault.empty()) reason = "the layer over the window collides as often as the clip did";
      return false;
    }
    for (double s = 0.5, step = 0.25; step >= 0.125; step /= 2) {
      Clip trial;
      SampleDetection d;
      const bool asGood = build(s, collisionCount(again.perSample), trial, d);
      if (asGood) {
        best = std::move(trial);
        again = std::move(d);
        strength = s;
      }
      s += asGood ? -step : step;  // tried 1/2, then 1/4 or 3/4
    }
    if (!withinTurn(c_, clip_, best, w.joints, w, o_)) {
      reason = "with the layers before it, the layer turns a joint more than the largest turn allowed";
      return false;
    }
    // A clip smoother than the gentlest layer (two keys: no acceleration at all) takes the layer
    // eased over maxEase: no ease could keep its peak within 1.5× of nothing.
    const double gentlest = 6.0 * strength * turn * o_.substeps / (o_.maxEase * o_.maxEase);
    if (peakAfter(best) > 1.5 * originalPeak_ && (ease < o_.maxEase || 1.5 * originalPeak_ >= gentlest)) {
      if (ease < o_.maxEase) continue;
      reason = "the layer raises the peak angular acceleration above 1.5 times the clip's own";
      return false;
    }
    w.maxAngleDeg = strength * degrees(turn);
    for (size_t j = 0; j < inside.size(); ++j) r.after[inside[j]] = std::move(again.perSample[j]);
    r.clip = std::move(best);
    r.windows.push_back(w);
    turns_.emplace_back();
    for (const auto& [node, delta] : deltas) turns_.back().push_back({node, glm::slerp(Quat(1, 0, 0, 0), delta, strength)});
    return true;
  }
}

void Repairer::run(RepairResult& r) {
  std::vector<std::pair<LimbPair, int>> givenUp;  // (pair, first sample) of periods no layer was kept for
  for (int round = 0; round < o_.maxCorrections && r.fault.empty(); ++round) {
    // The longest period not given up (ties: the earliest), as the planner chooses (section 4.1).
    const auto periods = periodsOf(r);
    const IntersectionPeriod* longest = nullptr;
    for (const auto& p : periods) {
      if (std::find(givenUp.begin(), givenUp.end(), std::pair{p.pair, p.first}) != givenUp.end()) continue;
      if (!longest || p.length() > longest->length() || (p.length() == longest->length() && p.first < longest->first)) longest = &p;
    }
    if (!longest) break;
    reportProgress(o_, r, RepairProgress::Step::Repairing);
    Correction correction;
    if (repairPeriod(*longest, r, correction) || !r.fault.empty()) continue;
    correction.pair = longest->pair;
    correction.periodFrom = timeAt(r, longest->first);
    correction.periodTo = timeAt(r, longest->last);
    r.failed.push_back(correction);
    givenUp.push_back({longest->pair, longest->first});
  }
  prune(r);
}

// The original clip with each layer's turns (the same operations, in the same order, as they were
// first applied: without a change, the very clip `run` made).
Clip Repairer::rebuilt(const std::vector<RepairWindow>& windows, const LayerTurns& turns) const {
  Clip out = clip_;
  for (size_t i = 0; i < windows.size(); ++i)
    for (const auto& [node, delta] : turns[i]) applyLayer(rotationTrack(out, c_.skeleton, node, start_, end_), delta, windows[i], start_, end_, o_.fps);
  return out;
}

// Step 5's test of `turns` in place of turns_ (and of `narrower` in place of the layer's window), a
// change of layer `layer` only: kept (r.clip, r.windows, turns_, `peak` updated) when its window
// collides no more than now, no joint of a layer over the window ends beyond maxFreeTurn, and the
// peak acceleration stays within max(now, 1.5× original).
bool Repairer::tryTurns(RepairResult& r, size_t layer, LayerTurns turns, double& peak, const RepairWindow* narrower) {
  const RepairWindow& w = r.windows[layer];  // the window as it is (a narrower one should lie inside it: both are checked)
  std::vector<RepairWindow> windows = r.windows;
  if (narrower) windows[layer] = *narrower;
  Clip clip = rebuilt(windows, turns);
  // Only the samples whose pose the change moved are detected again (a plateau narrowed by a frame
  // moves the few around its end).
  std::vector<size_t> around = samplesIn(w, r.times), moved;
  if (narrower) {
    const std::vector<size_t> also = samplesIn(*narrower, r.times);
    around.insert(around.end(), also.begin(), also.end());
    std::sort(around.begin(), around.end());
    around.erase(std::unique(around.begin(), around.end()), around.end());
  }
  Pose was, is;
  for (size_t i : around) {
    samplePose(r.clip, c_.skeleton, r.times[i], was);
    samplePose(clip, c_.skeleton, r.times[i], is);
    if (was.rotations != is.rotations) moved.push_back(i);
  }
  const Selection changed = select(r, moved);
  SampleDetection d;
  if (!detectWindow(clip, changed.times, changed.before, changed.collisions, d)) return false;
  std::vector<int> joints;
  for (size_t j = 0; j < r.windows.size(); ++j) {
    const auto theirs = spans(r.windows[j], start_, end_), mine = spans(w, start_, end_);
    const bool overlap = std::any_of(theirs.begin(), theirs.end(), [&](const auto& a) {
      return std::any_of(mine.begin(), mine.end(), [&](const auto& b) { return a.first <= b.second && b.first <= a.second; });
    });
    if (!overlap) continue;
    for (const auto& turn : turns[j]) joints.push_back(turn.first);
  }
  if (!withinTurn(c_, clip_, clip, joints, w, o_) || (narrower && !withinTurn(c_, clip_, clip, joints, *narrower, o_))) return false;
  const double after = peakAfter(clip);
  if (after > std::max(peak, 1.5 * originalPeak_)) return false;
  for (size_t j = 0; j < moved.size(); ++j) r.after[moved[j]] = std::move(d.perSample[j]);
  r.clip = std::move(clip);
  r.windows = std::move(windows);
  turns_ = std::move(turns);
  peak = after;
  return true;
}

// Step 5, beyond the paper (the "reduce vertices" and "smooth" of OMPL's PathSimplifier): a layer
// made early is often needed less once later ones hold. Largest first (turn × window), each layer
// is simplified (simplifyLayer); what is dropped leaves its keys as they were. The clip is detected
// whole once more at the end, so r.after is that of the clip written.
void Repairer::prune(RepairResult& r) {
  if (!o_.simplify || r.windows.empty() || !r.fault.empty()) return;
  reportProgress(o_, r, RepairProgress::Step::Simplifying);
  std::vector<size_t> order(r.windows.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto cost = [&](size_t i) { return r.windows[i].maxAngleDeg * (r.windows[i].to - r.windows[i].from); };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return cost(a) > cost(b); });
  double peak = peakAfter(r.clip);
  const auto channels = std::count_if(r.clip.tracks.begin(), r.clip.tracks.end(), [](const Track& t) { return t.path == TrackPath::Rotation; });
  const double perDegreeSecond = 1.0 / (std::max(end_ - start_, 1.0 / o_.fps) * static_cast<double>(std::max<std::ptrdiff_t>(channels, 1)));
  bool changed = false;
  for (size_t i : order) changed = simplifyLayer(r, i, perDegreeSecond, peak) || changed;
  if (!changed) return;
  // The windows as kept: their joints and largest turns now, the dropped ones gone.
  std::vector<RepairWindow> kept;
  for (size_t i = 0; i < r.windows.size(); ++i) {
    if (turns_[i].empty()) continue;
    RepairWindow w = r.windows[i];
    w.joints.clear();
    w.maxAngleDeg = 0.0;
    for (const auto& [node, delta] : turns_[i]) {
      w.joints.push_back(node);
      w.maxAngleDeg = std::max(w.maxAngleDeg, degrees(angleBetween(Quat(1, 0, 0, 0), delta)));
    }
    kept.push_back(std::move(w));
  }
  r.windows = std::move(kept);
  SampleDetection whole = detectSamples(c_, &r.clip, r.times, backend_);
  r.after = whole.perSample;
  r.fault = whole.fault;
}

// Layer i dropped where the clip stays as free without it; else each of its joints dropped or
// scaled to ½ or ¾, and its plateau narrowed from each end toward the corrected frame. A try
// costs a detection of the window: it is made only when it could lower the mean deviation (over
// the clip's rotation channels and its length, motion_quality.h) by 0.01° or more — on a rig of
// hundreds of joints a single joint's turn hardly shows in it. True when something was kept.
bool Repairer::simplifyLayer(RepairResult& r, size_t i, double perDegreeSecond, double& peak) {
  auto worth = [&](double gainDeg) { return gainDeg * (r.windows[i].to - r.windows[i].from) * perDegreeSecond >= 0.01; };
  auto scaled = [&](int only, double factor) {  // turns_ with layer i's joint `only` (−1: all) scaled
    LayerTurns turns = turns_;
    auto& layer = turns[i];
    for (auto& [node, delta] : layer)
      if (only < 0 || node == only) delta = glm::slerp(Quat(1, 0, 0, 0), delta, factor);
    if (factor == 0.0) std::erase_if(layer, [&](const auto& t) { return only < 0 || t.first == only; });
    return turns;
  };
  if (!worth(r.windows[i].maxAngleDeg)) return false;
  if (tryTurns(r, i, scaled(-1, 0.0), peak)) return true;
  bool changed = false;
  const auto joints = turns_[i];
  for (const auto& [node, delta] : joints)
    for (double factor : {0.0, 0.5, 0.75}) {
      if (factor == 0.0 && joints.size() == 1) continue;  // the whole layer, tried above
      if (worth((1.0 - factor) * degrees(angleBetween(Quat(1, 0, 0, 0), delta))) && tryTurns(r, i, scaled(node, factor), peak)) {
        changed = true;
        break;
      }
    }
  if (turns_[i].empty()) return changed;
  // Each end of the plateau moves inward a frame at a time while the clip stays as free, past the
  // corrected frame if later layers hold it (measured against halving the way to the corrected
  // frame, twice: the Fox's Run 2.43° → 2.0° mean).
  for (const bool left : {true, false})
    for (;;) {
      RepairWindow w = r.windows[i];
      double& end = left ? w.plateauFrom : w.plateauTo;
      const double moved = end + (left ? 1.0 : -1.0) / o_.fps;
      if (w.plateauTo - w.plateauFrom < 0.5 / o_.fps || !worth(w.maxAngleDeg / o_.fps / std::max(w.to - w.from, 1e-9))) break;
      end = onFrame(moved, !left);  // a plateau across a loop's seam reaches past the end
      setEdges(w);  // (a plateau that leaves a loop no room for its ease stays the whole clip)
      if ((w.plateauFrom == r.windows[i].plateauFrom && w.plateauTo == r.windows[i].plateauTo) || !tryTurns(r, i, turns_, peak, &w)) break;
      changed = true;
    }
  return changed;
}

constexpr size_t kDiagnosed = 8;  // periods searched again by diagnose(), the longest first

// RepairResult::unfreed: each period still colliding, searched once more at its middle frame, the
// whole pose at once, within ever larger turns from the original clip.
void diagnose(const Character& c, const Clip& clip, CollisionBackend& backend, const RepairOptions& o, RepairResult& r) {
  const double bound = degrees(o.planner.maxFreeTurn);
  std::vector<double> bounds = {bound};
  for (const double b : {25.0, 30.0, 45.0, 60.0, 90.0})
    if (b > bound + 1e-9) bounds.push_back(b);
  std::vector<std::unique_ptr<FrameCorrector>> correctors(bounds.size());  // made when first needed
  const double start = clip.startTime(), end = clip.endTime();
  // The longest first, and only the first eight searched: a clip the repair gave up on may keep
  // many periods, and each search costs as much as one of step 2's.
  std::vector<IntersectionPeriod> periods = intersectionPeriods(r.after);
  std::stable_sort(periods.begin(), periods.end(),
                   [](const IntersectionPeriod& x, const IntersectionPeriod& y) { return x.length() > y.length(); });
  for (size_t index = 0; index < periods.size(); ++index) {
    const IntersectionPeriod& period = periods[index];
    RepairResult::Unfreed u;
    u.pair = period.pair;
    u.periodFrom = r.times[static_cast<size_t>(period.first)];
    u.periodTo = r.times[static_cast<size_t>(period.last)];
    u.frameTime = std::clamp(start + std::round((0.5 * (u.periodFrom + u.periodTo) - start) * o.fps) / o.fps, start, end);
    for (const Correction& k : r.failed)
      if (k.pair == u.pair && k.periodFrom <= u.periodTo + 1e-9 && k.periodTo >= u.periodFrom - 1e-9) u.reason = k.reason;
    if (u.reason.empty()) u.reason = "the repair stopped at its limit of " + std::to_string(o.maxCorrections) + " layers before this period";
    for (size_t i = 0; i < bounds.size() && u.freedWithinDeg == 0.0 && index < kDiagnosed; ++i) {
      if (!correctors[i]) {
        PlannerOptions p = plannerOptions(o, o.coneRings);  // the repair's own bound, kept inside as its search keeps it
        if (i > 0) p.maxFreeTurn = radians(bounds[i]);
        correctors[i] = std::make_unique<FrameCorrector>(c, backend, p);
      }
      Pose pose;
      Correction tried;
      u.searchedDeg = bounds[i];
      if (correctors[i]->correct(r.clip, u.frameTime, u.pair, pose, tried, {.turnReference = &clip, .tolerated = {}, .asLayer = true}))
        u.freedWithinDeg = bounds[i];
    }
    r.unfreed.push_back(u);
  }
}

}  // namespace

RepairResult repair(const Character& c, const Clip& clip, CollisionBackend& backend, const RepairOptions& o) {
  RepairResult r;
  r.clip = clip;
  r.times = sampleTimes(clip.startTime(), clip.endTime(), o.fps, o.substeps);
  SampleDetection detected = detectSamples(c, &r.clip, r.times, backend);
  r.before = detected.perSample;
  r.after = r.before;
  r.fault = detected.fault;
  if (!r.fault.empty()) return r;
  Repairer repairer(c, clip, backend, o);
  repairer.run(r);
  if (r.collisionFree() || !r.fault.empty()) return r;
  // Which layers come first changes what the later ones find: where one pair at a time leaves
  // collisions, the periods left are taken again with the whole pose freed at once, over the
  // layers made so far (a humanoid scenario, long-sequence, is freed so; the Fox's Run in 3 s
  // where a second repair from the start took 2.3 s more and ended worse).
  repairer.wholePoses();
  repairer.run(r);
  if (r.collisionFree() || !r.fault.empty()) return r;
  reportProgress(o, r, RepairProgress::Step::Diagnosing);
  diagnose(c, clip, backend, o, r);
  return r;
}

}  // namespace untangle
