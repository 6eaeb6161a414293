#include "untangle/core/planner.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>

#include "untangle/core/detect.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/posed_geometry.h"
#include "untangle/core/text.h"

namespace untangle {
namespace {
// For each limb, the point of its rest geometry farthest from its joint, in the limb's frame: the
// end point E of a leaf limb (DESIGN.md "Words").
std::vector<Vec3> leafTips(const Character& c) {
  std::vector<Mat4> rest(static_cast<size_t>(c.skeleton.nodeCount()));
  computeWorld(c.skeleton, Pose::rest(c.skeleton), rest);
  std::vector<Vec3> tip(rest.size(), Vec3(0.0));
  std::vector<double> best(rest.size(), -1.0);  // squared distances
  std::vector<Mat4> toLimb(rest.size());
  for (size_t n = 0; n < rest.size(); ++n) toLimb[n] = glm::inverse(rest[n]);
  for (const MeshInstance& m : c.meshes) {
    const std::vector<Vec3> posed = posedPositions(m, rest);  // stored positions: morph weights not applied
    for (size_t t = 0; t < m.triangleLimb.size(); ++t) {
      const size_t limb = static_cast<size_t>(m.triangleLimb[t]);
      for (size_t k = 0; k < 3; ++k) {
        const Vec3 local = transformPoint(toLimb[limb], posed[m.mesh.indices[3 * t + k]]);
        if (glm::dot(local, local) > best[limb]) best[limb] = glm::dot(local, local), tip[limb] = local;
      }
    }
  }
  return tip;
}

// The index of the key of `track` at time t (to 1 µs), -1 when there is none.
int keyAt(const Track& track, double t) {
  const double tolerance = timeTolerance(t);
  for (auto k = std::lower_bound(track.times.begin(), track.times.end(), t - tolerance); k != track.times.end() && *k < t + tolerance; ++k)
    if (std::abs(*k - t) < tolerance) return static_cast<int>(k - track.times.begin());
  return -1;
}

void eraseKey(Track& track, int k) {
  const size_t c = static_cast<size_t>(track.components), at = static_cast<size_t>(k) * c;
  track.times.erase(track.times.begin() + k);
  for (std::vector<double>* v : {&track.values, &track.inTangents, &track.outTangents})
    if (!v->empty()) v->erase(v->begin() + static_cast<std::ptrdiff_t>(at), v->begin() + static_cast<std::ptrdiff_t>(at + c));
}

// The nodes whose rotation track has a key at t.
std::vector<int> keyedJoints(const Clip& clip, double t) {
  std::vector<int> joints;
  for (const Track& track : clip.tracks)
    if (track.path == TrackPath::Rotation && keyAt(track, t) >= 0) joints.push_back(track.node);
  return joints;
}

// q as the file will store it (x, y, z, w in float), like every sub-key.
std::vector<double> storedValue(const Quat& q) {
  return {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)};
}

// Sets key k of a rotation track to q, as the file will store it (storedValue), in place.
void setRotationKey(Track& track, int k, const Quat& q) {
  const size_t at = 4 * static_cast<size_t>(k);
  track.values[at] = static_cast<float>(q.x), track.values[at + 1] = static_cast<float>(q.y);
  track.values[at + 2] = static_cast<float>(q.z), track.values[at + 3] = static_cast<float>(q.w);
}

Quat rotationKey(const Track& track, int k) {
  const size_t at = 4 * static_cast<size_t>(k);
  return quatFromXyzw(track.values[at], track.values[at + 1], track.values[at + 2], track.values[at + 3]);
}

// Per node, how many limbs (nodes with triangles) lie at or below it.
std::vector<int> subtreeLimbCounts(const Character& c) {
  const std::vector<bool> limbs = c.limbFlags();
  std::vector<int> count(static_cast<size_t>(c.skeleton.nodeCount()), 0);
  for (int node = 0; node < c.skeleton.nodeCount(); ++node)
    if (limbs[static_cast<size_t>(node)])
      for (int n = node; n >= 0; n = c.skeleton.parent(n)) ++count[static_cast<size_t>(n)];
  return count;
}

// What every planner of one character computes alike (leafTips reads every vertex): once per plan().
struct PlannerBasis {
  explicit PlannerBasis(const Character& c) : tree(c.limbTree()), tips(leafTips(c)), subtreeLimbs(subtreeLimbCounts(c)) {}
  LimbTree tree;
  std::vector<Vec3> tips;
  std::vector<int> subtreeLimbs;  // per node, the limbs at or below it
};

constexpr size_t kDetectGrain = 8;  // a detection's samples per chunk on PlannerOptions::parallel's threads

// The detection at `times` in `clip`: in runs of consecutive samples on `parallel`'s threads when
// set (each backend refits its skinned limbs once per run it takes, not per sample), else on
// `backend`. The same answer either way.
SampleDetection detectOn(const Character& c, const Clip& clip, std::span<const double> times, CollisionBackend& backend,
                         const ParallelChunks& parallel) {
  return parallel ? detectSamples(c, &clip, times, parallel, kDetectGrain) : detectSamples(c, &clip, times, backend);
}

// Lowers `a` to `v` if v is smaller, whatever other threads store meanwhile (an atomic minimum).
void lowerTo(std::atomic<size_t>& a, size_t v) {
  for (size_t f = a; v < f && !a.compare_exchange_weak(f, v);) {}
}

class Planner {
 public:
  Planner(const Character& c, const PlannerBasis& basis, CollisionBackend& backend, const PlannerOptions& o)
      : c_(c), s_(c.skeleton), tree_(basis.tree), backend_(backend), o_(o), tips_(basis.tips), subtreeLimbs_(basis.subtreeLimbs),
        world_(static_cast<size_t>(s_.nodeCount())) {}

  PlanResult run(const Clip& clip, std::span<const double> clipTimes, std::vector<std::vector<LimbPair>> now, size_t offset, int cap);
  /// Section 4 at one sample of `clip`: leaves the corrected pose in pose_ when it returns true.
  bool correctFrame(const Clip& clip, const FrameCorrector::Context& context, double t, const LimbPair& pair, Correction& correction,
                    Pose& corrected) {
    clip_ = clip;
    times_ = sampleTimes(clip.startTime(), clip.endTime(), o_.fps, o_.substeps);
    const auto at = std::lower_bound(times_.begin(), times_.end(), t - 1e-9);
    if (at == times_.end() || std::abs(*at - t) > 1e-9) times_.insert(at, t);  // t need not lie on the grid
    clipTimes_ = times_;
    Search search = searchAt(static_cast<int>(std::lower_bound(times_.begin(), times_.end(), t - 1e-9) - times_.begin()),
                             context.turnReference);
    search.tolerated.assign(context.tolerated.begin(), context.tolerated.end());
    std::erase(search.tolerated, pair);
    search.asLayer = context.asLayer;
    const bool ok = correctAt(search, pair, correction);
    corrected = pose_;
    return ok;
  }

 private:
  struct Choice {
    int member = -1, start = -1, fixed = -1;  // member index; positions in the member
  };
  // One correction's context (section 4.1: one frame, one period's pair): where the search runs,
  // against what, and what it has tried. searchAt() sets up the frame; the caller, the rest.
  struct Search {
    int sample = 0;                   // the corrected frame, as an index into times_
    double time = 0.0;
    Pose framePose;                   // the clip's pose there
    Pose reference;                   // free joints turn at most maxFreeTurn from it (the clip's, or the turn reference's)
    std::vector<Mat4> before, after;  // world transforms at the frames before and after it (4.2's E0, E1)
    std::vector<LimbPair> tolerated;  // contacts the corrected pose may keep (FrameCorrector::Context)
    bool asLayer = false;             // aroundIsFree adds the corrected turns to the motion around the frame
    bool wholeSpan = false;           // aroundIsFree checks from the key before the frame to the key after it
    int spanBudget = 0;               // wholeSpan: candidates per member searched
    int tried = 0;                    // candidate positions tried
    int budget = 0;                   // where the current member's search stops
    int depth = 0;                    // Fig. 2's inner Move: limbs moved below the starting one
    int steps = 0;                    // partial steps taken (at most PlannerOptions::partialSteps)
    // Beyond the paper: Move widened to the joints without triangles that carry other limbs too
    // (positionsOf), below `lowest`, the pair's lowest common ancestor; `carried`, the limbs outside
    // the member that the widened turn being tried moves, checked with it.
    bool widened = false;
    int lowest = -1;
    std::vector<int> carried;
    std::optional<std::vector<Quat>> fallback;  // the first pose free at the frame but not around it
  };

  // A key at t changes the motion only between the keys around it on the tracks it was added to
  // (existing keys and tangents stay): detect again at those samples only. On a faulty pose,
  // `now` ends before it and the fault is returned.
  std::string redetect(std::vector<std::vector<LimbPair>>& now, double t, const std::vector<int>& joints) {
    const auto [offset, end] = samplesAround(t, joints);
    const std::span<const double> around = std::span<const double>(times_).subspan(offset, end - offset);
    SampleDetection d = detectOn(c_, clip_, around, backend_, o_.parallel);
    for (size_t i = 0; i < d.perSample.size(); ++i) now[offset + i] = std::move(d.perSample[i]);
    if (!d.fault.empty()) now.resize(offset + d.perSample.size());
    return d.fault;
  }
  // The samples [first, end) between the keys before and after t on the tracks of `joints` (a
  // key at t itself is neither): all a key at t changes.
  std::pair<size_t, size_t> samplesAround(double t, const std::vector<int>& joints) const {
    double lo = t, hi = t;
    for (int node : joints) {
      const std::vector<double>& keys = clip_.tracks[static_cast<size_t>(clip_.findTrack(node, TrackPath::Rotation))].times;
      const auto below = std::lower_bound(keys.begin(), keys.end(), t - timeTolerance(t)), above = std::upper_bound(keys.begin(), keys.end(), t + timeTolerance(t));
      lo = std::min(lo, below == keys.begin() ? times_.front() : *(below - 1));
      hi = std::max(hi, above == keys.end() ? times_.back() : *above);
    }
    return {static_cast<size_t>(std::lower_bound(times_.begin(), times_.end(), lo - 1e-9) - times_.begin()),
            static_cast<size_t>(std::upper_bound(times_.begin(), times_.end(), hi + 1e-9) - times_.begin())};
  }
  void apply() {
    computeWorld(s_, pose_, world_);
    backend_.setPose(world_, pose_);
  }
  static bool isTolerated(const Search& search, const LimbPair& p) {
    return std::find(search.tolerated.begin(), search.tolerated.end(), p) != search.tolerated.end();
  }
  // backend_.collides(limb), not counting the contacts in search.tolerated.
  bool collides(const Search& search, int limb) { return collidesOn(backend_, search, limb); }
  static bool collidesOn(CollisionBackend& backend, const Search& search, int limb) {
    if (search.tolerated.empty()) return backend.collides(limb);
    std::vector<int> others;
    partnersIn(search.tolerated, limb, others);
    return backend.collidesExcept(limb, others);
  }
  // The other limb of each pair in `pairs` that `limb` is in, appended to `out`.
  static void partnersIn(std::span<const LimbPair> pairs, int limb, std::vector<int>& out) {
    for (const LimbPair& p : pairs)
      if (p.a == limb || p.b == limb) out.push_back(p.a == limb ? p.b : p.a);
  }
  // The end point E of the limb at `position` in `member`, for the world transforms `world`.
  Vec3 endPoint(const std::vector<int>& member, size_t position, const std::vector<Mat4>& world) const {
    if (position + 1 < member.size()) return Vec3(world[static_cast<size_t>(member[position + 1])][3]);
    const int limb = member[position];
    return transformPoint(world[static_cast<size_t>(limb)], tips_[static_cast<size_t>(limb)]);
  }
  std::vector<Mat4> worldAt(double t) const {
    Pose p;
    samplePose(clip_, s_, std::clamp(t, clipTimes_.front(), clipTimes_.back()), p);
    std::vector<Mat4> w(static_cast<size_t>(s_.nodeCount()));
    computeWorld(s_, p, w);
    return w;
  }
  int memberContaining(int limb) const {
    const auto members = tree_.members();
    for (size_t m = 0; m < members.size(); ++m)
      if (LimbTree::positionInMember(members[m], limb) >= 0) return static_cast<int>(m);
    return -1;
  }
  int lowestCommonAncestor(const LimbPair& pair) const {
    int node = pair.a;
    while (node >= 0 && !s_.isAncestorOrSelf(node, pair.b)) node = s_.parent(node);
    return node;
  }
  // The limbs at or below `joint` that are not in `member`: what a widened turn of it moves besides.
  std::vector<int> limbsCarried(int joint, const std::vector<int>& member) const {
    std::vector<int> out;
    for (const int limb : tree_.limbs())
      if (s_.isAncestorOrSelf(joint, limb) && LimbTree::positionInMember(member, limb) < 0) out.push_back(limb);
    return out;
  }
  bool oneMember(const LimbPair& pair) const { return s_.isAncestorOrSelf(pair.a, pair.b) || s_.isAncestorOrSelf(pair.b, pair.a); }
  static int sharedPrefix(const std::vector<int>& a, const std::vector<int>& b) {
    int n = 0;
    while (static_cast<size_t>(n) < std::min(a.size(), b.size()) && a[static_cast<size_t>(n)] == b[static_cast<size_t>(n)]) ++n;
    return n - 1;  // position of the last shared limb (−1: none)
  }
  Search searchAt(int sample, const Clip* turnReference);
  Choice choose(const Search& search, const LimbPair& pair, const std::vector<LimbPair>& now, int otherThan = -1);
  std::vector<std::pair<int, Quat>> positionsOf(const Search& search, const std::vector<int>& member, int start);
  bool move(Search& search, const std::vector<int>& member, int fixed, int start);
  size_t firstFreeTurn(const Search& search, const std::vector<Quat>& saved, int limb, std::span<const std::pair<int, Quat>> turns);
  bool reduceOverlap(Search& search, const LimbPair& pair, const std::vector<LimbPair>& colliding);
  bool aroundIsFree(const Search& search, const std::vector<int>& member);
  // The `nearest` first of them only (by distance, then ordered by candidateWeight).
  std::vector<Quat> candidates(const Search& search, const std::vector<int>& member, int position, int joint,
                               size_t nearest = std::numeric_limits<size_t>::max());
  void addSubkey(double t, Correction& correction);
  void simplify(const Clip& original, std::vector<double>& subkeys, std::vector<std::vector<LimbPair>>& now);
  bool keepIfNoWorse(double t, const std::vector<int>& joints, const Clip& before, std::vector<std::vector<LimbPair>>& now);
  bool retime(const Clip& original, std::vector<double>& subkeys, std::vector<std::vector<LimbPair>>& now);
  void polish(const Clip& original, double t, std::vector<std::vector<LimbPair>>& now);
  std::vector<int> polishJoints(double t) const;
  bool freeAt(std::vector<double>& times, std::vector<int>& limbs, RotationBlend blend);
  bool hitAt(const Clip& clip, CollisionBackend& backend, Pose& p, std::vector<Mat4>& world, double time, std::vector<int>& limbs,
             RotationBlend blend) const;
  // Calls work(i, backend) for i = 0, 1, ... while it returns true, on backend_ in order; with
  // o_.parallel and more than one item, on its threads, each taking the next item when free
  // (items are taken in order, so every item before the one that returned false was taken),
  // each call on a backend no other running call uses (on the planner's own thread, that may be
  // backend_ itself). aroundIsFree and keepIfNoWorse check their samples so, firstFreeTurn its
  // turns, and polish() scores and checks its moves.
  // work(i, backend, scratch) gets a pose and world transforms of its own to sample into, kept
  // from one item to the next on the same call; each call starts with an empty pose.
  struct Scratch {
    Pose pose;
    std::vector<Mat4> world;
  };
  template <typename Work>
  void onThreads(size_t items, const Work& work) {
    if (!o_.parallel || items <= 1) {
      Scratch scratch{Pose(), std::vector<Mat4>(world_.size())};
      for (size_t i = 0; i < items && work(i, backend_, scratch); ++i) {}
      return;
    }
    std::atomic<size_t> next{0};
    std::atomic<bool> stop{false};
    o_.parallel(std::min(items, kCheckThreads), 1, [&](size_t, size_t, CollisionBackend& backend) {
      Scratch scratch{Pose(), std::vector<Mat4>(world_.size())};
      for (size_t i; !stop && (i = next++) < items;)
        if (!work(i, backend, scratch)) stop = true;
    });
  }
  static constexpr size_t kCheckThreads = 8;  // at most this many threads take part in onThreads
  class MoveChecks;
  // The effort (motion_quality.h) of the rotation tracks of `joints` alone: what a change to those
  // tracks changes of the clip's.
  double effortOf(const std::vector<int>& joints) const { return figuresOf(joints, nullptr).effort; }
  static long long collisionsIn(const std::vector<std::vector<LimbPair>>& now, size_t first, size_t last) {
    return collisionCount(std::span<const std::vector<LimbPair>>(now).subspan(first, last - first));
  }
  // What rotation track `index` would hold at t without its key there (its neighbours' blend).
  Quat withoutKey(size_t index, double t) const {
    Track without = clip_.tracks[index];
    if (const int k = keyAt(without, t); k >= 0) eraseKey(without, k);
    std::vector<double> v(4);
    sampleTrack(without, t, v);
    return quatFromXyzw(v[0], v[1], v[2], v[3]);
  }
  // The figures of the rotation tracks of `joints` alone, with `original` their deviation from its.
  // Over `times` only when given (motionFiguresAt), else over the clip.
  MotionFigures figuresOf(const std::vector<int>& joints, const Clip* original, std::span<const double> times = {}) const {
    return figuresIn(clip_, joints, original, times);
  }
  MotionFigures figuresIn(const Clip& clip, const std::vector<int>& joints, const Clip* original, std::span<const double> times) const {
    Clip some, reference;
    for (const int node : joints) {
      some.tracks.push_back(clip.tracks[static_cast<size_t>(clip.findTrack(node, TrackPath::Rotation))]);
      if (const int k = original ? original->findTrack(node, TrackPath::Rotation) : -1; k >= 0)
        reference.tracks.push_back(original->tracks[static_cast<size_t>(k)]);
    }
    return times.empty() ? motionFigures(s_, some, o_.fps, o_.substeps, original ? &reference : nullptr)
                         : motionFiguresAt(s_, some, times, original ? &reference : nullptr);
  }
  bool correctAt(Search& search, const LimbPair& pair, Correction& correction);
  // PlannerOptions::progress, when set.
  void report(PlanProgress::Step step, size_t subkeys, const std::vector<std::vector<LimbPair>>& now, int polished = 0) const {
    if (o_.progress) o_.progress({step, static_cast<int>(subkeys), collisionCount(now), collisionsBefore_, polished});
  }
  // The first index of times_ that is a frame.
  size_t firstFrame() const {
    const size_t k = static_cast<size_t>(o_.substeps);
    return (k - offset_ % k) % k;
  }
  const IntersectionPeriod* selectPeriod(const std::vector<IntersectionPeriod>& periods) const;
  int chooseFrame(const IntersectionPeriod& period, const std::vector<int>& excluded) const;
  std::vector<double> framesBetweenKeys(double a, double b, double& middle, double* length = nullptr) const;
  void subkeyAt(int sample, Correction& correction);

  const Character& c_;
  const Skeleton& s_;
  const LimbTree& tree_;
  CollisionBackend& backend_;
  const PlannerOptions& o_;
  const std::vector<Vec3>& tips_;
  const std::vector<int>& subtreeLimbs_;  // per node, the limbs at or below it
  std::vector<double> times_;  // the samples planned on: the clip's, or those of one stretch of it (plan())
  size_t offset_ = 0;          // times_[0]'s index among the clip's samples (a frame every `substeps` of those)
  std::span<const double> clipTimes_;  // the clip's samples (times_ but for a stretch): its motion read around the stretch's ends
  Clip clip_;
  // What simplify did to sub-keyframes, in order: (from, to) a move or a merge, (from, −1) a removal.
  std::vector<std::pair<double, double>> retimed_;
  long long collisionsBefore_ = 0;  // the plain interpolation's, for report()
  Pose pose_;  // the pose being searched (a correction's result when it succeeds)
  std::vector<Mat4> world_;
};

// Section 4.1: the member to move, its starting limb and its fixed limbs, other collisions of
// the same member at that frame merged in. With `otherThan` (a member index), the pair's other
// member: beyond the paper, tried when the one that moved most cannot clear the pair alone.
Planner::Choice Planner::choose(const Search& search, const LimbPair& pair, const std::vector<LimbPair>& now, int otherThan) {
  const auto members = tree_.members();
  Choice choice;
  auto startAndFixed = [&](const std::vector<int>& member, const LimbPair& p, int& start, int& fixed) {
    const int pa = LimbTree::positionInMember(member, p.a), pb = LimbTree::positionInMember(member, p.b);
    if (pa >= 0 && pb >= 0) {  // one member: fix up to the limb nearer the root
      start = std::max(pa, pb);
      fixed = std::min(pa, pb);
      return pa != pb;
    }
    if (pa < 0 && pb < 0) return false;
    const int on = pa >= 0 ? pa : pb, other = pa >= 0 ? p.b : p.a;
    start = on;
    fixed = sharedPrefix(member, members[static_cast<size_t>(memberContaining(other))]);
    return start > fixed;
  };
  if (oneMember(pair)) {
    choice.member = memberContaining(s_.isAncestorOrSelf(pair.a, pair.b) ? pair.b : pair.a);
  } else {
    // Two members: the one whose end points moved most between the frames around t moves.
    const int ma = memberContaining(pair.a), mb = memberContaining(pair.b);
    auto motion = [&](int m) {
      const auto& member = members[static_cast<size_t>(m)];
      const int shared = sharedPrefix(member, members[static_cast<size_t>(m == ma ? mb : ma)]);
      double sum = 0.0;
      for (size_t i = static_cast<size_t>(shared + 1); i < member.size(); ++i)
        sum += glm::length(endPoint(member, i, search.after) - endPoint(member, i, search.before));
      return sum;
    };
    choice.member = otherThan >= 0 ? (otherThan == ma ? mb : ma) : motion(ma) >= motion(mb) ? ma : mb;
  }
  const auto& member = members[static_cast<size_t>(choice.member)];
  startAndFixed(member, pair, choice.start, choice.fixed);
  for (const LimbPair& other : now) {
    int start, fixed;
    if (other == pair || !startAndFixed(member, other, start, fixed)) continue;
    choice.start = std::min(choice.start, start);
    choice.fixed = std::min(choice.fixed, fixed);
  }
  if (choice.start <= choice.fixed) choice.start = choice.fixed + 1;
  return choice;
}

// Section 4.2: positions of the limb's end point E on the sphere S(B, |BE|), on planes
// perpendicular to E0E1 between the planes through E0 and E1 (the one through E first); as local
// joint rotations within the joint's limits (minimal swing; hinge and 2-DOF joints projected onto
// their axes), ordered by candidateWeight: the turn, then the comfort within the limits.
}  // namespace

std::vector<Vec3> candidateEndPoints(const Vec3& b, const Vec3& e, const Vec3& e0, const Vec3& e1, const PlannerOptions& o) {
  const double radius = glm::length(e - b);
  if (radius < 1e-9) return {};
  Vec3 u = e1 - e0;
  double span = glm::length(u);
  if (span < 1e-6 * radius) {
    // The end point did not move between the frames: planes across BE instead, from E's own
    // (x = 0, d = |BE|) back through B to the far side of the sphere (x = −2|BE|).
    u = (e - b) / radius;
    span = -2.0 * radius;
  } else {
    u /= span;
  }
  const Vec3 v = anyPerpendicular(u), w = glm::cross(u, v);
  struct Sample {
    double score;
    Vec3 point;
  };
  std::vector<Sample> samples;
  std::vector<double> xs = {glm::dot(e - e0, u)};  // the plane through E first
  for (int k = 0; k < o.planes; ++k) xs.push_back(span * k / std::max(1, o.planes - 1));
  for (double x : xs) {
    const double d = glm::dot(e0 + x * u - b, u);  // signed distance of the plane from B
    if (std::abs(d) >= radius) continue;
    const Vec3 centre = b + d * u;
    const double rho = std::sqrt(radius * radius - d * d);
    for (int k = 0; k < o.pointsPerCircle; ++k) {
      const double a = 2.0 * kPi * k / o.pointsPerCircle;
      const Vec3 q = centre + rho * (std::cos(a) * v + std::sin(a) * w);
      samples.push_back({glm::length(q - e), q});
    }
  }
  // Beyond the paper: rings around E itself, for corrections that must stay small (repair), where
  // the planes between E0 and E1 of a baked clip's neighbouring frames hold few positions near E.
  const Vec3 along = (e - b) / radius, across = anyPerpendicular(along), third = glm::cross(along, across);
  for (int ring = 1; ring <= o.coneRings; ++ring) {
    const double angle = std::min(o.maxFreeTurn, kPi) * ring / o.coneRings;
    for (int k = 0; k < o.pointsPerCircle; ++k) {
      const double a = 2.0 * kPi * (k + 0.5 * (ring % 2)) / o.pointsPerCircle;
      const Vec3 q = b + radius * (std::cos(angle) * along + std::sin(angle) * (std::cos(a) * across + std::sin(a) * third));
      samples.push_back({glm::length(q - e), q});
    }
  }
  std::stable_sort(samples.begin(), samples.end(), [](const Sample& x, const Sample& y) { return x.score < y.score; });
  std::vector<Vec3> points;
  points.reserve(samples.size());
  for (const Sample& sample : samples) points.push_back(sample.point);
  return points;
}

double candidateWeight(const JointLimits& limits, const Quat& rest, const Quat& current, const Quat& local) {
  double discomfort = 0.0;
  if (!limits.isFree()) {
    const std::array<double, 3> angles = limits.angles(glm::conjugate(rest) * local);
    for (size_t i = 0; i < limits.axes().size(); ++i) {
      const DofAxis& axis = limits.axes()[i];
      const double half = 0.5 * (axis.max - axis.min);
      if (half <= 0.0) continue;
      const double x = std::min(1.0, std::abs(angles[i] - 0.5 * (axis.max + axis.min)) / half);
      discomfort = std::max(discomfort, x * x * x * x);
    }
  }
  return (1.0 - std::abs(glm::dot(current, local))) * (1.0 + discomfort);
}

namespace {

std::vector<Quat> Planner::candidates(const Search& search, const std::vector<int>& member, int position, int joint, size_t nearest) {
  const size_t p = static_cast<size_t>(position);
  const Vec3 b = Vec3(world_[static_cast<size_t>(joint)][3]);
  const Vec3 e = endPoint(member, p, world_);
  const std::vector<Vec3> points = candidateEndPoints(b, e, endPoint(member, p, search.before), endPoint(member, p, search.after), o_);
  std::vector<Quat> out;
  if (points.empty()) return out;
  const double radius = glm::length(e - b);
  const int parent = s_.parent(joint);
  // The world swing W becomes the local turn Nᵀ·W·N, N the parent frame's axes (its columns
  // normalized). A mirrored parent (a valid file may scale a limb by −1) has improper axes, and
  // Nᵀ·W·N is still a rotation: computed from matrices there, from quaternions otherwise. A frame
  // scaled to nothing has no axes: the joint offers no positions.
  const Mat4 parentWorld = parent < 0 ? Mat4(1.0) : world_[static_cast<size_t>(parent)];
  const double handedness = glm::determinant(Mat3(parentWorld));
  const Mat3 axes = axesOf(parentWorld);
  double entries = 0.0;  // unit columns: finite unless a column underflowed to 0/0
  for (int k = 0; k < 3; ++k) entries += axes[k].x + axes[k].y + axes[k].z;
  if (!(std::abs(handedness) > 0.0) || !std::isfinite(entries)) return {};
  const Quat parentRotation = handedness > 0.0 ? glm::quat_cast(axes) : Quat(1, 0, 0, 0);
  auto toLocal = [&](const Quat& swing) {
    return handedness > 0.0 ? glm::conjugate(parentRotation) * swing * parentRotation : glm::quat_cast(glm::transpose(axes) * glm::mat3_cast(swing) * axes);
  };
  const Quat current = pose_.rotations[static_cast<size_t>(joint)];
  const Quat rest = s_.node(joint).rest.rotation;
  const JointLimits& limits = c_.limits[static_cast<size_t>(joint)];
  if (limits.dofCount() == 0) return out;  // fixed: the clip's own rotation stays, even off rest
  const Vec3 from = (e - b) / radius;
  for (const Vec3& point : points) {
    if (out.size() >= nearest) break;
    const Quat swing = swingBetween(from, glm::normalize(point - b));
    Quat local = glm::normalize(toLocal(swing) * current);
    if (!limits.isFree()) {
      const Quat offset = projectOntoAxes(limits, glm::conjugate(rest) * local);
      if (!limits.contains(offset)) continue;
      local = glm::normalize(rest * offset);
    }
    if (limits.isFree() && angleBetween(local, search.reference.rotations[static_cast<size_t>(joint)]) > o_.maxFreeTurn) continue;
    if (glm::dot(local, current) < 0.0) local = -local;
    // Closer than 1e-4 rad to the current rotation or to a candidate already in: |q·q'| > cos(5e-5)
    // (a dot product, where angleBetween's atan2 made this quadratic loop a tenth of a repair).
    const double same = std::cos(0.5e-4);
    if (glm::dot(local, current) > same) continue;
    if (std::any_of(out.begin(), out.end(), [&](const Quat& q) { return std::abs(glm::dot(q, local)) > same; })) continue;
    out.push_back(local);
  }
  if (limits.isFree() || !o_.comfort) return out;  // a free joint's distance order is its turn order (one joint, one radius)
  std::vector<std::pair<double, Quat>> weighed;
  for (const Quat& q : out) weighed.push_back({candidateWeight(limits, rest, current, q), q});
  std::stable_sort(weighed.begin(), weighed.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  for (size_t i = 0; i < out.size(); ++i) out[i] = weighed[i].second;
  return out;
}

// Fig. 2 of the paper: Move(fixed, start) on one member. Beyond the paper, a position of the whole
// member is kept only if the motion through the new sub-keyframe is also free for this member at
// the substeps around the frame (else the next correction would have no frame left to use); the
// first free position is remembered as the fallback when no position passes that test.
// The positions of the limb at `start` in `member`: rotations of its own joint, then (beyond the
// paper) of the joints without triangles between it and the limb above it in the member (a neck
// between a torso and a head), nearest first: each turns the limb about another point. Widened
// (search.widened, the member's own chain only): instead the joints without triangles there that
// carry other limbs too (a robot's torso and abdomen between its body and a shoulder, carrying the
// head and the other arm), below the pair's lowest common ancestor: one at or above it moves both
// limbs of the pair alike.
std::vector<std::pair<int, Quat>> Planner::positionsOf(const Search& search, const std::vector<int>& member, int start) {
  const int limb = member[static_cast<size_t>(start)];
  std::vector<std::pair<int, Quat>> positions;
  const int above = start > 0 ? member[static_cast<size_t>(start) - 1] : -1;
  const bool widened = search.widened && search.depth == 0;
  for (int joint = limb; joint >= 0 && joint != above; joint = s_.parent(joint)) {
    // A joint that carries other limbs than this one's subtree (a chest that also carries the arms)
    // moves limbs the paper's search never checks: only the widened search turns it.
    const bool branch = subtreeLimbs_[static_cast<size_t>(joint)] != subtreeLimbs_[static_cast<size_t>(limb)];
    if (branch && (!widened || s_.isAncestorOrSelf(joint, search.lowest))) break;
    if (branch == widened) {
      // Below a limb that just moved, only the nearest positions: a far one undoes what the parent did.
      const std::vector<Quat> turns =
          candidates(search, member, start, joint, search.depth > 0 ? static_cast<size_t>(o_.childCandidates) : std::numeric_limits<size_t>::max());
      for (const Quat& q : turns) positions.push_back({joint, q});
    }
    if (above < 0) break;  // a member's root limb turns about its own joint only
  }
  return positions;
}

bool Planner::move(Search& search, const std::vector<int>& member, int fixed, int start) {
  const int limb = member[static_cast<size_t>(start)];
  const std::vector<Quat> saved = pose_.rotations;
  const std::vector<std::pair<int, Quat>> positions = positionsOf(search, member, start);
  for (size_t k = 0; k < positions.size();) {
    // Each position tried counts against the budget, up to the first one free for `limb`.
    if (search.tried >= search.budget) {  // the next one would pass it
      ++search.tried;
      break;
    }
    const size_t end = k + std::min(positions.size() - k, static_cast<size_t>(search.budget - search.tried));
    const size_t at = k + firstFreeTurn(search, saved, limb, std::span(positions).subspan(k, end - k));
    search.tried += static_cast<int>(std::min(at + 1, end) - k);
    k = std::min(at + 1, end);
    if (at == end) continue;
    const int joint = positions[at].first;
    if (search.depth == 0) search.carried = search.widened ? limbsCarried(joint, member) : std::vector<int>{};
    bool free = true;
    for (size_t i = static_cast<size_t>(start) + 1; i < member.size() && free; ++i) {
      if (!collides(search, member[i])) continue;
      ++search.depth;
      free = move(search, member, start, static_cast<int>(i));
      --search.depth;
      apply();  // a moved child changed the pose
    }
    for (size_t i = 0; i < search.carried.size() && free && search.depth == 0; ++i) free = !collides(search, search.carried[i]);
    if (free && search.depth == 0 && !aroundIsFree(search, member)) {
      if (!search.fallback) search.fallback = pose_.rotations;
      free = false;
    }
    if (free) return true;
  }
  pose_.rotations = saved;
  apply();
  if (start - 1 <= fixed || search.tried > search.budget) return false;
  return move(search, member, fixed, start - 1);
}

// The index in `turns` of the first one with which `limb` is free, each turning its joint from the
// rotations `saved`, leaving pose_ at that turn, applied. When none is (turns.size()), pose_ and
// backend_ hold some pose: the caller sets and applies one before it uses backend_ again. On
// o_.parallel's threads a few turns at once (onThreads): the same index, since every turn before
// the first free one found was checked.
size_t Planner::firstFreeTurn(const Search& search, const std::vector<Quat>& saved, int limb, std::span<const std::pair<int, Quat>> turns) {
  auto turn = [&](Pose& p, size_t i) {
    p.rotations = saved;
    p.rotations[static_cast<size_t>(turns[i].first)] = turns[i].second;
  };
  if (!o_.parallel || turns.size() <= 1) {
    for (size_t i = 0; i < turns.size(); ++i) {
      turn(pose_, i);
      apply();
      if (!collides(search, limb)) return i;
    }
    return turns.size();
  }
  std::atomic<size_t> first{turns.size()};
  onThreads(turns.size(), [&](size_t i, CollisionBackend& b, Scratch& x) {
    if (x.pose.rotations.empty()) x.pose = pose_;  // the frame's translations, scales and weights
    turn(x.pose, i);
    computeWorld(s_, x.pose, x.world);
    b.setPose(x.world, x.pose);
    if (collidesOn(b, search, limb)) return true;
    lowerTo(first, i);
    return false;
  });
  if (first < turns.size()) {
    turn(pose_, first);
    apply();
  }
  return first;
}

// True when, with the current pose inserted as a sub-keyframe (search.asLayer: with its turns from
// the frame's pose added to the motion, as a layer adds them), no limb of `member` collides at the
// samples between the frames before and after the corrected one (search.wholeSpan: between the
// keys before and after it), contacts in search.tolerated aside.
bool Planner::aroundIsFree(const Search& search, const std::vector<int>& member) {
  const int k = o_.substeps, at = search.sample;
  int lo = std::max(0, at - k), hi = std::min(static_cast<int>(times_.size()) - 1, at + k);
  if (search.wholeSpan) {
    const std::vector<double> keys = clip_.keyTimes();
    const auto next = std::upper_bound(keys.begin(), keys.end(), search.time + timeTolerance(search.time));
    const double before = next == keys.begin() ? times_.front() : *(next - 1), after = next == keys.end() ? times_.back() : *next;
    lo = static_cast<int>(std::lower_bound(times_.begin(), times_.end(), before) - times_.begin());
    hi = static_cast<int>(std::upper_bound(times_.begin(), times_.end(), after) - times_.begin()) - 1;
  }
  std::optional<Clip> keep;  // the clip before the trial sub-keyframe
  std::vector<std::pair<int, Quat>> turns;  // asLayer: per joint changed, corrected · sampled⁻¹
  if (search.asLayer) {
    turns = turnsBetween(search.framePose, pose_);
  } else {
    keep = clip_;
    Correction scratch;
    addSubkey(search.time, scratch);
  }
  // Outward from the frame: a collision the new key causes shows nearest it first. On
  // o_.parallel's threads, which read clip_ as it stands (onThreads).
  std::vector<size_t> order;
  for (int d = 1; d <= std::max(at - lo, hi - at); ++d)
    for (const int i : {at - d, at + d})
      if (i >= lo && i <= hi) order.push_back(static_cast<size_t>(i));
  std::atomic<bool> free{true};
  onThreads(order.size(), [&](size_t o, CollisionBackend& b, Scratch& x) {
    if (!free) return false;
    Pose& p = x.pose;
    samplePose(clip_, s_, times_[order[o]], p);
    for (const auto& [node, turn] : turns) p.rotations[static_cast<size_t>(node)] = turn * p.rotations[static_cast<size_t>(node)];
    computeWorld(s_, p, x.world);
    b.setPose(x.world, p);
    const auto hit = [&](int limb) { return collidesOn(b, search, limb); };
    if (std::any_of(member.begin(), member.end(), hit) || std::any_of(search.carried.begin(), search.carried.end(), hit)) free = false;
    return static_cast<bool>(free);
  });
  if (keep) clip_ = std::move(*keep);
  apply();
  return free;
}

// Section 3: the corrected pose becomes a sub-keyframe on the joints it changed, with values as
// the file will store them (float), so what was checked is what any viewer plays.
void Planner::addSubkey(double t, Correction& correction) {
  Pose interpolated;
  samplePose(clip_, s_, t, interpolated);
  Interpolation mode = Interpolation::Linear;
  for (const Track& track : clip_.tracks)
    if (track.path == TrackPath::Rotation) mode = track.interpolation;
  for (int node = 0; node < s_.nodeCount(); ++node) {
    const Quat q = pose_.rotations[static_cast<size_t>(node)];
    if (angleBetween(q, interpolated.rotations[static_cast<size_t>(node)]) < 1e-9) continue;
    int index = clip_.findTrack(node, TrackPath::Rotation);
    if (index < 0) {  // a joint without a track held its rest rotation all along: keep it so
      Track track;
      track.node = node;
      track.path = TrackPath::Rotation;
      track.interpolation = mode == Interpolation::CubicSpline ? Interpolation::Linear : mode;
      const Quat r = s_.node(node).rest.rotation;
      for (double at : {times_.front(), times_.back()}) {
        if (!track.times.empty() && track.times.back() == at) continue;
        track.times.push_back(at);
        track.values.insert(track.values.end(), {r.x, r.y, r.z, r.w});
      }
      if (mode == Interpolation::CubicSpline) makeCatmullRom(track);
      clip_.tracks.push_back(std::move(track));
      index = static_cast<int>(clip_.tracks.size()) - 1;
    }
    Track& track = clip_.tracks[static_cast<size_t>(index)];
    if (const int k = keyAt(track, t); k >= 0) {  // a baked clip's own key (repair's trial sub-keyframe): set, not doubled
      const bool flip = k > 0 && glm::dot(q, rotationKey(track, k - 1)) < 0.0;  // the hemisphere insertKey would give it
      setRotationKey(track, k, flip ? -q : q);
    } else {
      insertKey(track, storedTime(t), storedValue(q));
    }
    correction.changedJoints.push_back(node);
  }
}

// The context of a correction at sample `sample` (Search): its frame's pose, the poses its turns
// are measured from (turnReference's, else the clip's own) and the frames around it.
Planner::Search Planner::searchAt(int sample, const Clip* turnReference) {
  Search search;
  search.sample = sample;
  search.time = times_[static_cast<size_t>(sample)];
  samplePose(clip_, s_, search.time, search.framePose);
  search.reference = search.framePose;
  if (turnReference) samplePose(*turnReference, s_, search.time, search.reference);
  search.before = worldAt(search.time - 1.0 / o_.fps);
  search.after = worldAt(search.time + 1.0 / o_.fps);
  return search;
}

// Section 4.1, last paragraph, and Fig. 2: moves members until the pose at the search's frame is
// free (every remaining collision at this frame in one correction; the period's pair first), but
// for the contacts in search.tolerated. A frame that is itself free (the period collides between
// frames) moves the pair's member until the motion around the frame is free. The pose found is
// left in pose_.
bool Planner::correctAt(Search& search, const LimbPair& period, Correction& correction) {
  const auto members = tree_.members();
  pose_ = search.framePose;
  bool success = false;
  for (int round = 0; round < 16; ++round) {
    apply();
    std::vector<LimbPair> colliding;
    backend_.collidingPairs(colliding);
    std::erase_if(colliding, [&](const LimbPair& p) { return isTolerated(search, p); });
    const bool betweenFrames = round == 0 && colliding.empty();
    if (colliding.empty() && !betweenFrames) {
      success = true;
      break;
    }
    const LimbPair pair = betweenFrames || std::find(colliding.begin(), colliding.end(), period) != colliding.end() ? period : colliding.front();
    const Choice choice = choose(search, pair, colliding);
    const bool first = correction.member < 0;
    auto record = [&](const Choice& c) {  // the first round's member, as the report names it
      if (!first) return;
      const auto& m = members[static_cast<size_t>(c.member)];
      correction.member = c.member;
      correction.startLimb = m[static_cast<size_t>(c.start)];
      correction.fixedLimbs.assign(m.begin(), m.begin() + c.fixed + 1);
    };
    record(choice);
    search.fallback.reset();
    const int budget = search.wholeSpan ? search.spanBudget : o_.maxCandidates;
    // The member that moved most, then (beyond the paper) the pair's other member, each from the
    // same pose with its own budget; then both again with Move widened (positionsOf).
    std::vector<Choice> choices = {choice};
    if (!oneMember(pair)) choices.push_back(choose(search, pair, colliding, choice.member));
    search.lowest = lowestCommonAncestor(pair);
    bool moved = false;
    for (const bool widened : {false, true}) {
      search.widened = widened;
      for (size_t i = 0; i < choices.size() && !moved && !search.fallback; ++i) {
        search.budget = search.tried + budget;
        moved = move(search, members[static_cast<size_t>(choices[i].member)], choices[i].fixed, choices[i].start);
        if (moved && i > 0) record(choices[i]);
      }
    }
    search.widened = false;
    search.carried.clear();
    if (!moved && !search.fallback && !betweenFrames && !search.wholeSpan && search.steps < o_.partialSteps &&
        reduceOverlap(search, pair, colliding)) {
      ++search.steps;
      continue;
    }
    if (!moved) {
      // The whole-span pass takes no pose free at the frame only: the paper's search follows it.
      if (!search.fallback || betweenFrames || search.wholeSpan) break;
      pose_.rotations = *search.fallback;  // free at the frame, if not around it
    }
  }
  correction.candidatesTried = search.tried;
  return success;
}

// PlannerOptions::partialSteps: of the positions move() would try first for either member of the
// pair (each limb from the starting one up to the fixed ones, one joint turned), the one that
// most reduces the pair's overlap and brings no limb it moves into a contact that `colliding` and
// search.tolerated do not already hold. Left in pose_; false (pose_ unchanged) when none reduces it.
bool Planner::reduceOverlap(Search& search, const LimbPair& pair, const std::vector<LimbPair>& colliding) {
  const auto members = tree_.members();
  std::vector<Choice> choices = {choose(search, pair, colliding)};
  if (!oneMember(pair)) choices.push_back(choose(search, pair, colliding, choices.front().member));
  auto contactsAllowed = [&](int limb) {  // the limbs `limb` already touches at this frame
    std::vector<int> others;
    partnersIn(colliding, limb, others);
    partnersIn(search.tolerated, limb, others);
    return others;
  };
  const std::vector<Quat> saved = pose_.rotations;
  apply();
  search.budget = search.tried + o_.maxCandidates;
  double best = backend_.overlap(pair.a, pair.b);
  std::optional<std::vector<Quat>> bestPose;
  for (const Choice& choice : choices) {
    const auto& member = members[static_cast<size_t>(choice.member)];
    for (int start = choice.start; start > choice.fixed; --start)
      for (const auto& [joint, q] : positionsOf(search, member, start)) {
        if (++search.tried > search.budget) continue;
        pose_.rotations = saved;
        pose_.rotations[static_cast<size_t>(joint)] = q;
        apply();
        const double overlap = backend_.overlap(pair.a, pair.b);
        if (overlap >= best) continue;
        bool clean = true;
        for (size_t i = static_cast<size_t>(start); i < member.size() && clean; ++i)
          clean = !backend_.collidesExcept(member[i], contactsAllowed(member[i]));
        if (!clean) continue;
        best = overlap;
        bestPose = pose_.rotations;
      }
  }
  pose_.rotations = bestPose ? *bestPose : saved;
  apply();
  return bestPose.has_value();
}

// Keeps the edit just made to clip_ at sub-key time t on `joints` when the motion around it
// (between the keys on either side) collides no more than before, and updates `now` there; else
// restores `before`. Stops at the first sample that makes it worse.
bool Planner::keepIfNoWorse(double t, const std::vector<int>& joints, const Clip& before, std::vector<std::vector<LimbPair>>& now) {
  const auto [first, last] = samplesAround(t, joints);
  long long allowed = 0;
  std::vector<size_t> order;
  for (size_t i = first; i < last; ++i) allowed += static_cast<long long>(now[i].size()), order.push_back(i);
  // The samples nearest the edited key first: a collision it causes shows there first.
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return std::abs(times_[a] - t) < std::abs(times_[b] - t); });
  // On o_.parallel's threads, which read clip_ as it stands (onThreads): a fault or a count past
  // `allowed` met by any of them is one the whole count meets.
  std::vector<std::vector<LimbPair>> fresh(last - first);
  std::atomic<long long> count{0};
  std::atomic<bool> keep{true};
  onThreads(order.size(), [&](size_t o, CollisionBackend& b, Scratch& x) {
    if (!keep) return false;
    const size_t i = order[o];
    samplePose(clip_, s_, times_[i], x.pose);
    computeWorld(s_, x.pose, x.world);
    if (!worldFault(c_, x.world, times_[i]).empty()) return keep = false;
    b.setPose(x.world, x.pose);
    b.collidingPairs(fresh[i - first]);
    if ((count += static_cast<long long>(fresh[i - first].size())) > allowed) return keep = false;
    return true;
  });
  if (!keep) {
    clip_ = before;
    return false;
  }
  for (size_t i = first; i < last; ++i) now[i] = std::move(fresh[i - first]);
  return true;
}

// Beyond the paper, after its loop (the anchor is OMPL's PathSimplifier: reduce vertices, then
// smooth): (1) each sub-keyframe, the last added first, is removed when the motion stays as free
// without it (a later one often does its work); (1b) two with no key between them are merged into
// one, and each is slid toward the middle of the keys around it (retime); (2) over three passes,
// the keys of each one left, all its joints together, are moved half, a quarter or an eighth of
// the way toward what their tracks would be without them (their neighbours), as OMPL's smoothing
// moves a path's vertices toward the midpoint of theirs; (3) each joint's key is removed, or moved half or a quarter of
// the way toward its neighbours, then toward the plain interpolation; (4) a pattern search over
// each one's pose lowers its effort (polish; not on an approximate backend). Every step is kept
// only as far as the motion stays as free. Fewer keys and keys nearer their neighbours are less
// effort; nearer the plain interpolation, less deviation from what the animator keyed.
void Planner::simplify(const Clip& original, std::vector<double>& subkeys, std::vector<std::vector<LimbPair>>& now) {
  report(PlanProgress::Step::Simplifying, subkeys.size(), now);
  for (size_t i = subkeys.size(); i-- > 0;) {
    const double t = subkeys[i];
    const std::vector<int> joints = keyedJoints(clip_, t);
    const Clip before = clip_;
    for (Track& track : clip_.tracks)
      if (const int k = track.path == TrackPath::Rotation ? keyAt(track, t) : -1; k >= 0) eraseKey(track, k);
    if (keepIfNoWorse(t, joints, before, now)) {
      subkeys.erase(subkeys.begin() + static_cast<std::ptrdiff_t>(i));
      retimed_.push_back({t, -1.0});
    }
  }
  for (int pass = 0; pass < 3 && retime(original, subkeys, now); ++pass) {  // a move can make a merge possible
  }
  for (int pass = 0; pass < 3; ++pass) {
    for (const double t : subkeys) {
      const std::vector<int> joints = keyedJoints(clip_, t);
      std::vector<std::pair<size_t, Quat>> targets;
      for (const int node : joints) {
        const size_t index = static_cast<size_t>(clip_.findTrack(node, TrackPath::Rotation));
        targets.push_back({index, withoutKey(index, t)});
      }
      for (const double share : {0.5, 0.25, 0.125}) {
        const Clip before = clip_;
        for (const auto& [index, target] : targets) {
          const int k = keyAt(clip_.tracks[index], t);
          const Quat q = rotationKey(clip_.tracks[index], k);
          setRotationKey(clip_.tracks[index], k, glm::normalize(glm::slerp(q, glm::dot(q, target) < 0.0 ? -target : target, share)));
        }
        if (keepIfNoWorse(t, joints, before, now)) break;
      }
    }
  }
  Pose plain;
  for (const double t : std::vector<double>(subkeys)) {
    samplePose(original, s_, t, plain);
    for (const int node : keyedJoints(clip_, t)) {
      const size_t index = static_cast<size_t>(clip_.findTrack(node, TrackPath::Rotation));
      const int k = keyAt(clip_.tracks[index], t);
      Clip before = clip_;
      eraseKey(clip_.tracks[index], k);
      if (keepIfNoWorse(t, {node}, before, now)) continue;
      const Quat neighbours = withoutKey(index, t);
      for (const Quat& target : {neighbours, plain.rotations[static_cast<size_t>(node)]}) {
        for (const double share : {0.5, 0.25}) {
          const Quat q = rotationKey(clip_.tracks[index], k);
          before = clip_;
          setRotationKey(clip_.tracks[index], k, glm::normalize(glm::slerp(q, glm::dot(q, target) < 0.0 ? -target : target, share)));
          if (keepIfNoWorse(t, {node}, before, now)) break;
        }
      }
    }
  }
  if (!backend_.approximate())
    for (size_t i = 0; i < subkeys.size(); ++i) {
      report(PlanProgress::Step::Polishing, subkeys.size(), now, static_cast<int>(i));
      polish(original, subkeys[i], now);
    }
  std::erase_if(subkeys, [&](double t) {  // every joint's key removed
    const bool gone = keyedJoints(clip_, t).empty();
    if (gone) retimed_.push_back({t, -1.0});
    return gone;
  });
}

// Step (4)'s move: each joint turned `pulls[j]` radians toward what its track would hold without
// the key, then by turns[j].
struct PolishMove {
  std::vector<double> pulls;
  std::vector<Quat> turns;
  double effort = 0.0;
};

// The moves of size h over n joints that step (4) scores: one joint toward its neighbours, one
// joint about one of its axes (±x, ±y, ±z), such a turn with another joint toward its neighbours
// (the forearm swung out while the upper arm comes back), 8 random turns of all of them, and
// Hooke and Jeeves' pattern move (`kept`, the last move kept, again and twice over).
std::vector<PolishMove> polishMoves(size_t n, double h, Random& random, const std::optional<PolishMove>& kept) {
  const PolishMove still{std::vector<double>(n, 0.0), std::vector<Quat>(n, Quat(1, 0, 0, 0))};
  std::vector<PolishMove> moves;
  for (size_t a = 0; a < n; ++a) {
    moves.push_back(still);
    moves.back().pulls[a] = h;
    for (int axis = 0; axis < 6; ++axis) {
      Vec3 v(0.0);
      v[axis / 2] = axis % 2 ? -1.0 : 1.0;
      PolishMove turn = still;
      turn.turns[a] = axisAngle(v, h);
      moves.push_back(turn);
      for (size_t b = 0; b < n; ++b)
        if (b != a) {
          moves.push_back(turn);
          moves.back().pulls[b] = h;
        }
    }
  }
  for (int r = 0; r < 8; ++r) {
    moves.push_back(still);
    for (Quat& turn : moves.back().turns) {
      Vec3 axis;
      do axis = Vec3(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1));
      while (glm::dot(axis, axis) > 1.0 || glm::dot(axis, axis) < 1e-6);
      turn = axisAngle(glm::normalize(axis), h * random.uniform());
    }
  }
  if (kept) {
    moves.push_back(*kept);
    moves.push_back(*kept);
    for (size_t j = 0; j < n; ++j) moves.back().pulls[j] *= 2.0, moves.back().turns[j] = kept->turns[j] * kept->turns[j];
  }
  return moves;
}

// Step (4)'s variables at sub-key time t, at most 8: the joints keyed there, then the tracked
// joints one and two below them (the elbow below a keyed shoulder, the ankle below a hip), then
// the tracked ones above them that carry nothing else than their own limb and the chain (the
// upper arm above a keyed elbow, not the chest that carries the other arm and the head); never
// the root, nor a joint its limits fix.
std::vector<int> Planner::polishJoints(double t) const {
  std::vector<int> joints = keyedJoints(clip_, t);
  const size_t keyed = joints.size();
  auto add = [&](int node) {
    if (joints.size() < 8 && s_.parent(node) >= 0 && c_.limits[static_cast<size_t>(node)].dofCount() > 0 &&
        clip_.findTrack(node, TrackPath::Rotation) >= 0 && std::find(joints.begin(), joints.end(), node) == joints.end())
      joints.push_back(node);
  };
  for (int depth = 1; depth <= 2; ++depth)
    for (size_t i = 0; i < keyed; ++i)
      for (int node = 0; node < s_.nodeCount(); ++node) {
        int up = node;
        for (int d = 0; d < depth && up >= 0; ++d) up = s_.parent(up);
        if (up == joints[i]) add(node);
      }
  for (size_t i = 0; i < keyed; ++i)  // up while a joint adds at most its own limb to the chain below it
    for (int below = joints[i], up = s_.parent(below);
         up >= 0 && subtreeLimbs_[static_cast<size_t>(up)] - subtreeLimbs_[static_cast<size_t>(below)] <= 1; below = up, up = s_.parent(up))
      add(up);
  return joints;
}

// True when none of `limbs` collides in the motion at any of `times`, played with `blend`. A time
// and a limb that collide move to the front of their lists: the next try likely collides there.
bool Planner::freeAt(std::vector<double>& times, std::vector<int>& limbs, RotationBlend blend) {
  Pose p;
  for (size_t o = 0; o < times.size(); ++o)
    if (hitAt(clip_, backend_, p, world_, times[o], limbs, blend)) {
      std::rotate(times.begin(), times.begin() + static_cast<std::ptrdiff_t>(o), times.begin() + static_cast<std::ptrdiff_t>(o) + 1);
      return false;
    }
  return true;
}

// True when one of `limbs` collides (or the pose faults) at `time` in `clip`, played with `blend`,
// on `backend` (p and world: scratch); the limb that collides moves to the front of the list.
bool Planner::hitAt(const Clip& clip, CollisionBackend& backend, Pose& p, std::vector<Mat4>& world, double time, std::vector<int>& limbs,
                    RotationBlend blend) const {
  samplePose(clip, s_, time, p, blend);
  computeWorld(s_, p, world);
  if (!worldFault(c_, world, time).empty()) return true;
  backend.setPose(world, p);
  const auto limb = std::find_if(limbs.begin(), limbs.end(), [&](int l) { return backend.collides(l); });
  if (limb == limbs.end()) return false;
  std::rotate(limbs.begin(), limb, limb + 1);
  return true;
}

// polish()'s checks of its moves for collisions. Without PlannerOptions::parallel, on clip_ and
// backend_ as freeAt checks. With it, on its threads: per backend (one thread at a time uses
// one), a trial holding a copy of clip_ (which changes only in the keys polish moves until it
// ends), what those keys hold (which call and move), and the limbs list hitAt reorders (the order
// only speeds up the checks); onThreads gives each call its scratch pose.
class Planner::MoveChecks {
 public:
  using SetKeys = std::function<void(Clip&, const std::vector<Quat>&)>;
  using Apply = std::function<bool(Clip&, const PolishMove&)>;
  MoveChecks(Planner& planner, SetKeys setKeys, Apply apply, std::vector<int>& limbs)
      : p_(planner), setKeys_(std::move(setKeys)), apply_(std::move(apply)), limbs_(limbs) {}

  // The clip a move is scored on, with `b` (clip_, or b's trial).
  Clip& clipFor(CollisionBackend& b) { return p_.o_.parallel ? trialOn(b).clip : p_.clip_; }

  // The first of moves[0, count), each applied to the keys `base` (no moves: `base` itself,
  // count 1), under which no limb collides at any of `times` played with `blend`: its index, or
  // count; as freeAt checks them, a sample that collides moves to the front of `times`. With
  // threads, the moves are checked at times.front() a few at once (in order, on whichever thread
  // is free); the first that passes there at its other samples at once; a collision there puts
  // that sample in front (one of them, whichever a thread met first: the order only speeds up
  // the checks) and the search goes on after that move. The same answer as checking them in
  // order.
  size_t firstFree(const std::vector<Quat>& base, const PolishMove* moves, size_t count, std::vector<double>& times, RotationBlend blend) {
    if (!p_.o_.parallel || times.empty()) {
      size_t c = 0;
      for (; c < count; ++c) {
        setKeys_(p_.clip_, base);
        if ((!moves || apply_(p_.clip_, moves[c])) && p_.freeAt(times, limbs_, blend)) break;
      }
      setKeys_(p_.clip_, base);
      return c;
    }
    const size_t call = ++calls_;
    std::vector<std::atomic<bool>> failed(count);
    for (size_t c = 0; c < count;) {
      std::atomic<size_t> passed{count};  // the first move free at times.front()
      p_.onThreads(count - c, [&](size_t k, CollisionBackend& b, Scratch& scratch) {
        const size_t m = c + k;
        if (m >= passed) return false;
        if (failed[m]) return true;
        Trial& x = trialWith(b, call, base, moves, m);
        if (!x.within || p_.hitAt(x.clip, b, scratch.pose, scratch.world, times.front(), x.limbs, blend)) {
          failed[m] = true;
          return true;
        }
        lowerTo(passed, m);
        return false;
      });
      if (passed == count) return count;
      const size_t m = passed;
      std::atomic<size_t> hit{times.size()};  // a sample where moves[m] collides
      p_.onThreads(times.size() - 1, [&](size_t k, CollisionBackend& b, Scratch& scratch) {
        if (hit < times.size()) return false;
        Trial& x = trialWith(b, call, base, moves, m);
        if (!p_.hitAt(x.clip, b, scratch.pose, scratch.world, times[k + 1], x.limbs, blend)) return true;
        lowerTo(hit, k + 1);
        return false;
      });
      if (hit == times.size()) return m;
      failed[m] = true;
      const auto at = times.begin() + static_cast<std::ptrdiff_t>(hit.load());
      std::rotate(times.begin(), at, at + 1);
      c = m + 1;
    }
    return count;
  }

 private:
  struct Trial {
    Clip clip;
    std::vector<int> limbs;
    size_t call = 0, move = 0;
    bool within = true;
  };
  Trial& trialOn(CollisionBackend& b) {
    std::lock_guard lock(mutex_);
    auto& x = trials_[&b];
    if (!x) x = std::make_unique<Trial>(Trial{p_.clip_, limbs_, 0, 0, true});
    return *x;
  }
  // b's trial, holding `base` with moves[m] applied (no moves: `base`), for firstFree's call `call`.
  Trial& trialWith(CollisionBackend& b, size_t call, const std::vector<Quat>& base, const PolishMove* moves, size_t m) {
    Trial& x = trialOn(b);
    if (x.call != call || x.move != m) {
      setKeys_(x.clip, base);
      x.within = !moves || apply_(x.clip, moves[m]);
      x.call = call, x.move = m;
    }
    return x;
  }
  Planner& p_;
  SetKeys setKeys_;
  Apply apply_;
  std::vector<int>& limbs_;
  size_t calls_ = 0;
  std::mutex mutex_;
  std::map<const CollisionBackend*, std::unique_ptr<Trial>> trials_;
};

// Beyond the paper, step (4) of simplify: a pattern search over one sub-keyframe's pose that
// lowers the effort of its motion, as an animator nudges a breakdown until the motion flows (the
// candidates ordered by the effort they give, which the paper leaves as future work). Its
// variables are polishJoints' rotations at t. Each round scores polishMoves' moves of size h by
// the effort of those tracks, takes the least-effort one under which every limb those joints move
// stays free between the keys around t, else halves h (8° down to 0.5°), within
// PlannerOptions::polishTries checks. The pose kept is the last one on the way that strays no
// farther from the plain interpolation than the start and is also free halfway between the
// samples and as players that lerp quaternions play it (RotationBlend::Nlerp: Blender,
// ozz-animation): the search stops at the edge of a contact. Only a motion that is free there is
// polished.
void Planner::polish(const Clip& original, double t, std::vector<std::vector<LimbPair>>& now) {
  const std::vector<int> joints = polishJoints(t);
  if (joints.empty()) return;  // no joint keyed at t
  const Clip start = clip_;
  Pose plain;
  samplePose(original, s_, t, plain);
  std::vector<size_t> tracks;  // of `joints`, each given a key at t (on the curve as it plays, where it had none)
  std::vector<Quat> targets;   // what each would hold at t without its key there
  std::vector<bool> inserted;
  for (const int node : joints) {
    tracks.push_back(static_cast<size_t>(clip_.findTrack(node, TrackPath::Rotation)));
    targets.push_back(glm::normalize(withoutKey(tracks.back(), t)));
    Track& track = clip_.tracks[tracks.back()];
    inserted.push_back(keyAt(track, t) < 0);
    if (inserted.back()) {
      splitTrack(track, storedTime(t));
      const int k = keyAt(track, t);
      setRotationKey(track, k, rotationKey(track, k));  // as the file stores it
    }
  }
  const size_t n = joints.size();
  std::vector<int> moved;  // the limbs the joints move
  for (const int limb : tree_.limbs())
    if (std::any_of(joints.begin(), joints.end(), [&](int j) { return s_.isAncestorOrSelf(j, limb); })) moved.push_back(limb);
  // The samples between the keys around t, and halfway between them, nearest t first.
  const auto [first, last] = samplesAround(t, joints);
  std::vector<double> samples, midpoints;
  for (size_t i = first; i < last; ++i) {
    samples.push_back(times_[i]);
    if (i + 1 < last) midpoints.push_back(0.5 * (times_[i] + times_[i + 1]));
  }
  for (std::vector<double>* times : {&samples, &midpoints})
    std::stable_sort(times->begin(), times->end(), [&](double a, double b) { return std::abs(a - t) < std::abs(b - t); });
  // Applies a move to the keys at t in `clip`; false when a joint leaves its limits (free joints:
  // turns more than maxFreeTurn from the plain pose).
  auto applyIn = [&](Clip& clip, const PolishMove& m) {
    bool within = true;
    for (size_t j = 0; j < n && within; ++j) {
      if (m.pulls[j] == 0.0 && m.turns[j] == Quat(1, 0, 0, 0)) continue;
      const size_t node = static_cast<size_t>(joints[j]);
      Track& track = clip.tracks[tracks[j]];
      const int k = keyAt(track, t);
      const Quat was = rotationKey(track, k);
      Quat q = was;
      const Quat target = glm::dot(q, targets[j]) < 0.0 ? -targets[j] : targets[j];
      if (const double angle = angleBetween(q, target); m.pulls[j] > 0.0 && angle > 1e-9) q = glm::slerp(q, target, std::min(1.0, m.pulls[j] / angle));
      q = glm::normalize(q * m.turns[j]);
      if (const JointLimits& limits = c_.limits[node]; !limits.isFree()) {
        const Quat offset = projectOntoAxes(limits, glm::conjugate(s_.node(joints[j]).rest.rotation) * q);
        within = limits.contains(offset);
        q = glm::normalize(s_.node(joints[j]).rest.rotation * offset);
      } else {
        within = angleBetween(q, plain.rotations[node]) <= o_.maxFreeTurn;
      }
      setRotationKey(track, k, glm::dot(q, was) < 0.0 ? -q : q);  // on the key's own hemisphere, its tangents' too
    }
    return within;
  };
  // The keys at t of `joints`, and setting them back (the values are the file's floats already,
  // so setting them restores the clip bit for bit).
  auto keys = [&] {
    std::vector<Quat> q(n);
    for (size_t j = 0; j < n; ++j) q[j] = rotationKey(clip_.tracks[tracks[j]], keyAt(clip_.tracks[tracks[j]], t));
    return q;
  };
  auto setKeysIn = [&](Clip& clip, const std::vector<Quat>& q) {
    for (size_t j = 0; j < n; ++j) setRotationKey(clip.tracks[tracks[j]], keyAt(clip.tracks[tracks[j]], t), q[j]);
  };
  MoveChecks checks(*this, setKeysIn, applyIn, moved);
  if (checks.firstFree(keys(), nullptr, 1, samples, RotationBlend::Slerp) != 0) {
    clip_ = start;
    return;
  }
  const long long collisionsBefore = collisionsIn(now, first, last);
  // A key at t changes the figures at those samples, and the turns of the motion two beyond (the
  // keys around t may lie between samples).
  // (Of the whole clip: around a stretch's end key, the motion beyond it as it plays, its clip_
  // holding the keys on either side.)
  const size_t from = offset_ + first > 2 ? offset_ + first - 2 : 0;
  const std::span<const double> span = clipTimes_.subspan(from, std::min(offset_ + last + 2, clipTimes_.size()) - from);
  const double startDeviation = figuresOf(joints, &original, span).deviationMeanDeg;
  std::vector<std::vector<Quat>> path;  // the keys of the poses moved through that stray no farther than the start
  double effort = figuresOf(joints, nullptr, span).effort;
  int tries = 0;
  std::optional<PolishMove> kept;  // the last move kept
  Random random(0x706f6c697368ull ^ static_cast<uint64_t>(std::llround(t * 1e6)));
  for (double h = radians(8.0); h >= radians(0.5) && tries < o_.polishTries;) {
    std::vector<PolishMove> moves = polishMoves(n, h, random, kept);
    const std::vector<Quat> before = keys();
    onThreads(moves.size(), [&](size_t i, CollisionBackend& b, Scratch&) {
      Clip& clip = checks.clipFor(b);
      setKeysIn(clip, before);  // a copy may hold other keys (firstFree sets its own)
      moves[i].effort = applyIn(clip, moves[i]) ? figuresIn(clip, joints, nullptr, span).effort : std::numeric_limits<double>::infinity();
      setKeysIn(clip, before);
      return true;
    });
    std::stable_sort(moves.begin(), moves.end(), [](const PolishMove& x, const PolishMove& y) { return x.effort < y.effort; });
    // The moves that lower the effort, in that order, as many as the tries left; the first that
    // keeps the motion free is kept (on threads, those after it that were checked meanwhile
    // count for nothing: the same move on any number of threads).
    size_t lower = 0;
    while (lower < moves.size() && !(moves[lower].effort >= effort)) ++lower;
    const size_t left = static_cast<size_t>(o_.polishTries - tries), count = std::min(lower, left);
    kept.reset();
    if (const size_t found = checks.firstFree(before, moves.data(), count, samples, RotationBlend::Slerp); found < count) {
      const PolishMove& m = moves[found];
      tries += static_cast<int>(found + 1);
      applyIn(clip_, m);
      effort = m.effort;
      kept = m;
      if (figuresOf(joints, &original, span).deviationMeanDeg <= startDeviation) path.push_back(keys());
    } else {
      tries += static_cast<int>(count);
      h *= 0.5;
    }
  }
  // A newer pose of the way that is also free halfway between the samples and as players that
  // lerp quaternions play it: of the last 8, the newest; beyond them, galloping back (16, 32, ...
  // poses back), then halving the gap to the newest one that failed (the newest that passes when
  // those that pass come before those that fail), so a long way costs a few checks. A joint the
  // pose kept did not move loses the key it was given.
  auto passes = [&](size_t i) {
    return checks.firstFree(path[i], nullptr, 1, midpoints, RotationBlend::Slerp) == 0 &&
           checks.firstFree(path[i], nullptr, 1, samples, RotationBlend::Nlerp) == 0 &&
           checks.firstFree(path[i], nullptr, 1, midpoints, RotationBlend::Nlerp) == 0;
  };
  std::vector<size_t> backs;  // how far back from the newest pose each check looks
  for (size_t back = 1; back <= path.size(); back = back < 8 ? back + 1 : 2 * back) backs.push_back(back);
  if (!backs.empty() && backs.back() != path.size()) backs.push_back(path.size());  // the oldest one last
  std::optional<size_t> found;
  size_t failed = path.size();  // the oldest pose seen to fail, newer than `found`
  for (const size_t back : backs) {
    if (passes(path.size() - back)) {
      found = path.size() - back;
      break;
    }
    failed = path.size() - back;
  }
  while (found && failed - *found > 1) {
    const size_t mid = *found + (failed - *found) / 2;
    if (passes(mid)) found = mid;
    else failed = mid;
  }
  if (found) {
    setKeysIn(clip_, path[*found]);
    for (size_t j = 0; j < n; ++j)
      if (inserted[j] && angleBetween(path[*found][j], targets[j]) < 1e-6) eraseKey(clip_.tracks[tracks[j]], keyAt(clip_.tracks[tracks[j]], t));
    if (redetect(now, t, joints).empty() && collisionsIn(now, first, last) <= collisionsBefore) return;
    // not as free as it was, as the planner counts (a key erased above): keep the start
  }
  clip_ = start;
  redetect(now, t, joints);
}

// Beyond the paper, step (1b) of simplify: a breakdown key costs the least effort halfway between
// the keys around it (beside a key, the motion turns sharply twice), so, as an animator slides a
// breakdown along the timeline: two sub-keyframes with no key between them are replaced by one at
// the frame nearest the middle of the keys around them, holding the pose the motion had there or
// either one's pose; or one sub-keyframe is moved to a frame nearer that middle, with its pose.
// Each is kept, the first found, where the motion collides no more than before, each free joint
// stays within maxFreeTurn of the plain interpolation at its new time, and the effort of the
// tracks changed drops (for a merge: does not grow). "Keys" are those of every track: a sub-key
// goes only where no track has one. `subkeys` comes back in time order.
bool Planner::retime(const Clip& original, std::vector<double>& subkeys, std::vector<std::vector<LimbPair>>& now) {
  bool changed = false;
  double middle = 0.0;
  // Replaces the rotation keys at `from` (each a sub-keyframe) by keys at t holding `pose`'s rotations on `joints`.
  auto rekey = [&](std::span<const double> from, double t, const std::vector<int>& joints, const Pose& pose) {
    for (const double f : from)
      for (Track& track : clip_.tracks)
        if (const int k = track.path == TrackPath::Rotation ? keyAt(track, f) : -1; k >= 0) eraseKey(track, k);
    for (const int node : joints) {
      const Quat q = pose.rotations[static_cast<size_t>(node)];
      insertKey(clip_.tracks[static_cast<size_t>(clip_.findTrack(node, TrackPath::Rotation))], storedTime(t), storedValue(q));
    }
  };
  std::sort(subkeys.begin(), subkeys.end());
  Pose plain;
  auto tryRekey = [&](std::vector<double> from, double t, const Pose& pose, bool fewer) {
    std::vector<int> joints;
    for (const double f : from)
      for (const int node : keyedJoints(clip_, f))
        if (std::find(joints.begin(), joints.end(), node) == joints.end()) joints.push_back(node);
    samplePose(original, s_, t, plain);
    for (const int node : joints) {
      const size_t n = static_cast<size_t>(node);
      if (c_.limits[n].isFree() && angleBetween(pose.rotations[n], plain.rotations[n]) > o_.maxFreeTurn) return false;
    }
    const Clip before = clip_;
    const double was = effortOf(joints);
    rekey(from, t, joints, pose);
    const double after = effortOf(joints);
    if ((fewer ? after > was : after >= was) || !keepIfNoWorse(t, joints, before, now)) {
      clip_ = before;
      return false;
    }
    for (const double f : from) retimed_.push_back({f, t});
    std::erase_if(subkeys, [&](double k) { return std::find(from.begin(), from.end(), k) != from.end(); });
    subkeys.insert(std::lower_bound(subkeys.begin(), subkeys.end(), t), t);
    return true;
  };
  Pose p, a, b;
  auto merged = [&](size_t i) {
    const double t1 = subkeys[i], t2 = subkeys[i + 1];
    const std::vector<double> keys = clip_.keyTimes();
    if (std::upper_bound(keys.begin(), keys.end(), t1 + timeTolerance(t1)) != std::lower_bound(keys.begin(), keys.end(), t2 - timeTolerance(t2))) return false;
    samplePose(clip_, s_, t1, a);
    samplePose(clip_, s_, t2, b);
    for (const double t : framesBetweenKeys(t1, t2, middle)) {
      if (t < t1 - 1e-9 || t > t2 + 1e-9) continue;  // between the two: the motion's pose there passes both detours
      samplePose(clip_, s_, t, p);
      for (const Pose* pose : {&p, &a, &b}) {
        if ((pose == &a && t == t1) || (pose == &b && t == t2)) continue;  // that is p
        if (tryRekey({t1, t2}, t, *pose, true)) return true;
      }
    }
    return false;
  };
  for (size_t i = 0; i + 1 < subkeys.size();)  // the merged key, then with the one after it
    if (merged(i)) changed = true;
    else ++i;
  for (const double t : std::vector<double>(subkeys)) {
    const std::vector<double> frames = framesBetweenKeys(t, t, middle);
    samplePose(clip_, s_, t, p);
    // All the way to the middle, then half and a quarter of the way, on the frame nearest each.
    std::vector<double> tries;
    for (const double share : {1.0, 0.5, 0.25}) {
      const double goal = t + share * (middle - t);
      auto nearer = [&](double x, double y) { return std::abs(x - goal) < std::abs(y - goal); };
      const auto f = std::min_element(frames.begin(), frames.end(), nearer);
      if (f != frames.end() && std::abs(*f - middle) < std::abs(t - middle) - 1e-9 && !containsTime(tries, *f)) tries.push_back(*f);
    }
    for (const double f : tries)
      if (tryRekey({t}, f, p, false)) {
        changed = true;
        break;
      }
  }
  return changed;
}

// Section 4.1: the longest intersection period (ties: the earliest).
const IntersectionPeriod* Planner::selectPeriod(const std::vector<IntersectionPeriod>& periods) const {
  const IntersectionPeriod* longest = &periods[0];
  for (const auto& p : periods)
    if (p.length() > longest->length() || (p.length() == longest->length() && p.first < longest->first)) longest = &p;
  return longest;
}

// Section 4.1: the frame (every `substeps`-th sample) nearest the period's centre, within one frame
// of the period, that holds no key and was not given up (`excluded`); -1 when there is none.
int Planner::chooseFrame(const IntersectionPeriod& period, const std::vector<int>& excluded) const {
  const double frameStep = 1.0 / o_.fps;
  const std::vector<double> keyTimes = clip_.keyTimes();
  const double centre = times_[static_cast<size_t>((period.first + period.last) / 2)];
  const double from = times_[static_cast<size_t>(period.first)] - frameStep, to = times_[static_cast<size_t>(period.last)] + frameStep;
  int best = -1;
  for (size_t i = firstFrame(); i < times_.size(); i += static_cast<size_t>(o_.substeps)) {
    const double t = times_[i];
    const bool given = std::find(excluded.begin(), excluded.end(), static_cast<int>(i)) != excluded.end();
    if (containsTime(keyTimes, t) || given || t < from || t > to) continue;
    if (best < 0 || std::abs(t - centre) < std::abs(times_[static_cast<size_t>(best)] - centre)) best = static_cast<int>(i);
  }
  return best;
}

// Beyond the paper: the frames strictly between the key (of any track) at or before a and the one
// after b, nearest their middle first (ties: the earlier); `middle` gets that middle. Where a
// breakdown turns the motion least (retime, subkeyAt).
std::vector<double> Planner::framesBetweenKeys(double a, double b, double& middle, double* length) const {
  const std::vector<double> keys = clip_.keyTimes();
  const auto at = std::lower_bound(keys.begin(), keys.end(), a - timeTolerance(a));
  const double lo = at == keys.begin() ? times_.front() : *(at - 1);
  const auto above = std::upper_bound(keys.begin(), keys.end(), b + timeTolerance(b));
  const double hi = above == keys.end() ? times_.back() : *above;
  std::vector<double> frames;
  for (size_t i = firstFrame(); i < times_.size(); i += static_cast<size_t>(o_.substeps))
    if (times_[i] > lo + timeTolerance(lo) && times_[i] < hi - timeTolerance(hi)) frames.push_back(times_[i]);
  middle = 0.5 * (lo + hi);
  if (length) *length = hi - lo;
  std::stable_sort(frames.begin(), frames.end(), [&](double x, double y) { return std::abs(x - middle) < std::abs(y - middle); });
  return frames;
}

// Sections 4.1 (the member) and 4.2 (its new position, Fig. 2's Move) at frame `sample`, the
// pose found added as a sub-keyframe (section 3). Beyond the paper: first a search for a pose that
// frees the member over the whole span between the keys around the frame, at the frame nearest
// their middle and then at the frame itself (one sub-keyframe where the nearest pose would need
// several, as an animator keys it), then the paper's search. `correction` says what was tried;
// correction.success when a key was added.
void Planner::subkeyAt(int sample, Correction& correction) {
  const Correction unsearched = correction;
  bool success = false;
  int tried = 0;  // over every search below
  Search search;
  // The whole-span search at the frame nearest the middle of the keys around, then at the frame
  // itself: a breakdown halfway between two keys turns the motion the least. Then, with a third of
  // the candidates, at the frame nearest a third or two thirds of the way, whichever is nearer the
  // frame: where the limb must go round far, the pose halfway may need a turn past maxFreeTurn that
  // one nearer a key does not. A pose found there that changes nothing (the frame's own pose is
  // free over the span) is not one.
  const int full = o_.spanCandidates, third = o_.spanCandidates / 3;
  std::vector<std::pair<int, int>> spanFrames = {{sample, full}};     // (sample, candidates)
  double middle = 0.0, length = 0.0;
  const double t = times_[static_cast<size_t>(sample)];
  if (const std::vector<double> frames = framesBetweenKeys(t, t, middle, &length); !frames.empty()) {
    auto sampleNearest = [&](double x) {
      const double f = *std::min_element(frames.begin(), frames.end(), [&](double p, double q) { return std::abs(p - x) < std::abs(q - x); });
      return static_cast<int>(std::lower_bound(times_.begin(), times_.end(), f - 1e-9) - times_.begin());
    };
    const double near = std::abs(middle + length / 6.0 - t) < std::abs(middle - length / 6.0 - t) ? middle + length / 6.0 : middle - length / 6.0;
    spanFrames.clear();
    for (const auto& [at, budget] : {std::pair{sampleNearest(middle), full}, {sample, full}, {sampleNearest(near), third}})
      if (std::none_of(spanFrames.begin(), spanFrames.end(), [&](const auto& f) { return f.first == at; })) spanFrames.push_back({at, budget});
  }
  for (const auto& [at, budget] : spanFrames) {
    if (success || budget <= 0) break;
    correction = unsearched;
    search = searchAt(at, nullptr);
    search.wholeSpan = true;
    search.spanBudget = budget;
    success = correctAt(search, correction.pair, correction) && pose_.rotations != search.framePose.rotations;
    tried += search.tried;
    if (success) sample = at;
  }
  if (!success) {
    correction = unsearched;
    search = searchAt(sample, nullptr);
    success = correctAt(search, correction.pair, correction);
    tried += search.tried;
  }
  correction.time = times_[static_cast<size_t>(sample)];
  correction.frame = static_cast<int>(offset_ + static_cast<size_t>(sample)) / o_.substeps;
  correction.candidatesTried = tried;
  if (success) addSubkey(correction.time, correction);
  correction.success = success && !correction.changedJoints.empty();
  if (!correction.success)
    correction.reason = success ? "the free pose found is the plain interpolation itself (no joint changed), so it adds nothing"
                                : "no collision-free position among the " + std::to_string(tried) + " candidates tried for the member";
}

// Section 4.1's loop over one stretch of a clip (plan()): its samples those of `clipTimes` from
// `offset` on, `now` their collisions under the plain interpolation; at most
// `cap` sub-keyframes. The result's times, before and after are those of the stretch; `unsolved`
// and subkeyLimit are left to plan().
PlanResult Planner::run(const Clip& clip, std::span<const double> clipTimes, std::vector<std::vector<LimbPair>> now, size_t offset, int cap) {
  PlanResult result;
  clip_ = clip;
  retimed_.clear();
  times_.assign(clipTimes.begin() + static_cast<std::ptrdiff_t>(offset), clipTimes.begin() + static_cast<std::ptrdiff_t>(offset + now.size()));
  offset_ = offset;
  clipTimes_ = clipTimes;
  result.times = times_;
  result.before = now;
  collisionsBefore_ = collisionCount(now);
  report(PlanProgress::Step::Correcting, 0, now);
  std::vector<int> excluded;  // frames (sample indices) where a correction failed or changed nothing
  while (static_cast<int>(result.subkeyTimes.size()) < cap) {
    const auto periods = intersectionPeriods(now);
    if (periods.empty()) break;
    const IntersectionPeriod* longest = selectPeriod(periods);
    const int bestSample = chooseFrame(*longest, excluded);
    Correction correction;
    correction.pair = longest->pair;
    correction.periodFrom = times_[static_cast<size_t>(longest->first)];
    correction.periodTo = times_[static_cast<size_t>(longest->last)];
    if (bestSample < 0) {  // no frame left in reach: the animator needs a key here
      correction.inReach = false;
      // A key inside the period collides itself: no sub-keyframe can help (solve keeps the keys).
      const std::vector<double> keys = clip_.keyTimes();
      const auto key = std::find_if(keys.begin(), keys.end(), [&](double k) {
        return k >= correction.periodFrom - timeTolerance(k) && k <= correction.periodTo + timeTolerance(k);
      });
      if (key != keys.end())
        correction.reason = "the key at t=" + formatNumber(*key) +
                            " s collides itself, and solve keeps the animator's keys: `untangle repair` corrects a clip whose own keys collide";
      else
        correction.reason = excluded.empty() ? "no frame without a key lies within one frame of the period: add a key there"
                                             : "every frame within one frame of the period holds a key or could not be corrected: add a key there";
      result.corrections.push_back(correction);
      break;
    }
    const double t = times_[static_cast<size_t>(bestSample)];
    correction.time = t;
    correction.frame = static_cast<int>(offset_ + static_cast<size_t>(bestSample)) / o_.substeps;
    subkeyAt(bestSample, correction);
    result.corrections.push_back(correction);
    if (!correction.success) {
      excluded.push_back(bestSample);
      continue;
    }
    result.subkeyTimes.push_back(correction.time);
    result.fault = redetect(now, correction.time, correction.changedJoints);
    if (!result.fault.empty()) break;
    report(PlanProgress::Step::Correcting, result.subkeyTimes.size(), now);
  }
  result.subkeyLimitReached = result.fault.empty() && static_cast<int>(result.subkeyTimes.size()) >= cap && !intersectionPeriods(now).empty();
  if (o_.simplify && result.fault.empty()) {
    simplify(clip, result.subkeyTimes, now);
    for (Correction& k : result.corrections) {
      if (!k.success) continue;
      double at = k.time;  // where the simplification took it, event by event, up to its removal
      for (const auto& [from, to] : retimed_) {
        if (std::abs(from - at) > 1e-9) continue;
        if (to < 0.0) {
          k.removed = true;
          break;
        }
        at = to;
      }
      if (!k.removed && at != k.time) k.movedTo = at;
    }
  }
  std::sort(result.subkeyTimes.begin(), result.subkeyTimes.end());
  result.after = std::move(now);
  result.clip = clip_;
  return result;
}

// Beyond the paper: a clip's independent stretches. A sub-keyframe's keys change the motion only
// between the keys around them (insertKey leaves the keys and tangents around it), but a joint
// without a track gets one keyed at its rest rotation at the clip's start and end, which turns it
// over the whole clip. So the clip splits at the key times at which every joint the planner may
// turn (one that can move and carries a limb) has a rotation key: there each stretch is planned
// on its own, all at once on several threads (PlannerOptions::parallel), with the same plan on
// any number of them. A clip that leaves such a joint without a track is one stretch.
struct Stretch {
  double from = 0.0, to = 0.0;  // key times (the clip's start and end at the ends)
  size_t first = 0, last = 0;   // its samples [first, last] among the clip's: those within [from, to]
  template <class T>
  std::span<const T> of(std::span<const T> perSample) const {  // the entries of its samples
    return perSample.subspan(first, last + 1 - first);
  }
};

std::vector<Stretch> stretchesOf(const Character& c, const Clip& clip, std::span<const double> times, const PlannerBasis& basis) {
  std::vector<const Track*> rotations;  // of the joints the planner may turn
  for (int node = 0; node < c.skeleton.nodeCount(); ++node) {
    if (basis.subtreeLimbs[static_cast<size_t>(node)] == 0 || c.limits[static_cast<size_t>(node)].dofCount() == 0) continue;
    const int k = clip.findTrack(node, TrackPath::Rotation);
    if (k < 0) {
      rotations.clear();
      break;
    }
    rotations.push_back(&clip.tracks[static_cast<size_t>(k)]);
  }
  std::vector<double> bounds = {times.front()};
  if (!rotations.empty())
    for (const double b : rotations[0]->times) {
      if (b <= bounds.back() + timeTolerance(b) || b >= times.back() - timeTolerance(b)) continue;
      if (std::all_of(rotations.begin(), rotations.end(), [&](const Track* t) { return keyAt(*t, b) >= 0; })) bounds.push_back(b);
    }
  bounds.push_back(times.back());
  std::vector<Stretch> stretches;
  for (size_t k = 0; k + 1 < bounds.size(); ++k) {
    // Exactly within: a sample just before a key (its float time) plays the stretch before it only.
    Stretch s{bounds[k], bounds[k + 1]};
    s.first = static_cast<size_t>(std::lower_bound(times.begin(), times.end(), s.from) - times.begin());
    s.last = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), s.to) - times.begin()) - 1;
    stretches.push_back(s);
  }
  return stretches;
}

// The keys of `clip` that play within [from, to]: those there and the nearest on either side.
Clip clipWithin(const Clip& clip, double from, double to) {
  Clip part;
  part.name = clip.name;
  for (const Track& t : clip.tracks) {
    const auto lo = std::lower_bound(t.times.begin(), t.times.end(), from - timeTolerance(from));
    const auto hi = std::upper_bound(t.times.begin(), t.times.end(), to + timeTolerance(to));
    const size_t a = static_cast<size_t>(lo - t.times.begin()) - (lo == t.times.begin() ? 0 : 1);
    const size_t b = static_cast<size_t>(hi - t.times.begin()) + (hi == t.times.end() ? 0 : 1);
    Track& k = part.tracks.emplace_back();
    k.node = t.node, k.path = t.path, k.interpolation = t.interpolation, k.components = t.components;
    k.times.assign(t.times.begin() + static_cast<std::ptrdiff_t>(a), t.times.begin() + static_cast<std::ptrdiff_t>(b));
    const auto n = static_cast<size_t>(t.components);
    const auto slice = [&](const std::vector<double>& v) {
      return v.empty() ? v : std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(a * n), v.begin() + static_cast<std::ptrdiff_t>(b * n));
    };
    k.values = slice(t.values), k.inTangents = slice(t.inTangents), k.outTangents = slice(t.outTangents);
  }
  return part;
}

// Appends to `into` the keys of `from` within [lo, hi] (values and tangents as they are) that come
// after into's last key (a stretch's first keys are the one before's last).
void appendKeys(Track& into, const Track& from, double lo, double hi) {
  const auto n = static_cast<size_t>(from.components);
  const auto start = into.times.empty() ? std::lower_bound(from.times.begin(), from.times.end(), lo - timeTolerance(lo))
                                        : std::upper_bound(from.times.begin(), from.times.end(), std::max(lo - timeTolerance(lo), into.times.back()));
  for (auto k = static_cast<size_t>(start - from.times.begin()); k < from.times.size() && from.times[k] <= hi + timeTolerance(hi); ++k) {
    into.times.push_back(from.times[k]);
    const auto copy = [&](std::vector<double>& to, const std::vector<double>& v) {
      to.insert(to.end(), v.begin() + static_cast<std::ptrdiff_t>(k * n), v.begin() + static_cast<std::ptrdiff_t>((k + 1) * n));
    };
    copy(into.values, from.values);
    if (!from.inTangents.empty()) copy(into.inTangents, from.inTangents), copy(into.outTangents, from.outTangents);
  }
}

// The clip with every planned stretch's rotation keys (parts[s] null: stretch s as it was). With
// more than one stretch every joint the planner turns has a track (stretchesOf), so no stretch
// added one, and a stretch's clip (clipWithin) lists the original's tracks in their order.
Clip mergeClips(const Clip& original, std::span<const Stretch> stretches, std::span<const PlanResult* const> parts) {
  if (stretches.size() == 1) return parts[0] ? parts[0]->clip : original;
  Clip merged = original;
  const double start = stretches.front().from, end = stretches.back().to;
  for (size_t i = 0; i < original.tracks.size(); ++i) {
    const Track& had = original.tracks[i];
    if (had.path != TrackPath::Rotation) continue;
    Track& into = merged.tracks[i];
    into.times.clear(), into.values.clear(), into.inTangents.clear(), into.outTangents.clear();
    for (size_t s = 0; s < stretches.size(); ++s) {
      if (!parts[s]) continue;
      appendKeys(into, had, start, stretches[s].from);  // the keys since the last stretch planned
      appendKeys(into, parts[s]->clip.tracks[i], stretches[s].from, stretches[s].to);
    }
    appendKeys(into, had, start, end);
  }
  return merged;
}

}  // namespace

bool PlanResult::collisionFree() const {
  return fault.empty() && std::all_of(after.begin(), after.end(), [](const auto& s) { return s.empty(); });
}

namespace {

// PlannerOptions::progress over a clip's stretches, planned in any order or all at once: one
// report of the whole plan whenever what it shows changes, one at a time. The plan is correcting
// while any stretch is, then simplifying, then polishing; the collisions are all the stretches'
// (a sample where two meet counted once).
class ProgressOfStretches {
 public:
  ProgressOfStretches(const PlannerOptions& o, std::span<const std::vector<LimbPair>> before, std::span<const Stretch> stretches)
      : o_(o), parts_(stretches.size()), before_(collisionCount(before)) {
    for (size_t s = 0; s < stretches.size(); ++s) {
      parts_[s].collisions = collisionCount(stretches[s].of(before));
      parts_[s].done = parts_[s].collisions == 0;  // nothing to plan there
      if (s > 0 && stretches[s].first == stretches[s - 1].last) shared_ += static_cast<long long>(before[stretches[s].first].size());
    }
    if (o_.progress) o_.progress({PlanProgress::Step::Correcting, 0, before_, before_, 0});
  }
  // A stretch's planner's own report.
  std::function<void(const PlanProgress&)> of(size_t s) {
    if (!o_.progress) return {};
    return [this, s](const PlanProgress& p) {
      std::lock_guard lock(mutex_);
      Part& part = parts_[s];
      part.step = p.step;
      part.collisions = p.collisions;
      (p.step == PlanProgress::Step::Correcting ? part.found : part.subkeys) = p.subkeys;
      part.polished = p.polished;
      emit();
    };
  }
  void finished(size_t s, const PlanResult& r) {
    std::lock_guard lock(mutex_);
    parts_[s].done = true;
    parts_[s].subkeys = parts_[s].polished = static_cast<int>(r.subkeyTimes.size());
    parts_[s].collisions = collisionCount(r.after);
  }

 private:
  struct Part {
    PlanProgress::Step step = PlanProgress::Step::Correcting;
    long long collisions = 0;
    int found = 0, subkeys = 0, polished = 0;
    bool done = false;
  };
  void emit() {
    std::optional<PlanProgress::Step> step;
    for (const Part& p : parts_)
      if (!p.done && (!step || p.step < *step)) step = p.step;
    if (!step) return;
    PlanProgress now{*step, 0, -shared_, before_, 0};
    for (const Part& p : parts_) {
      now.collisions += p.collisions;
      now.subkeys += *step == PlanProgress::Step::Correcting ? p.found : p.done || p.step != PlanProgress::Step::Correcting ? p.subkeys : p.found;
      now.polished += p.done ? p.polished : p.step == PlanProgress::Step::Polishing ? p.polished : 0;
    }
    // Correcting: once per sub-keyframe found; then once per step, and per sub-keyframe polished.
    const bool changed = now.step != last_.step ||
                         (now.step == PlanProgress::Step::Correcting ? now.subkeys != last_.subkeys : now.polished != last_.polished);
    if (!changed) return;
    last_ = now;
    o_.progress(now);
  }
  const PlannerOptions& o_;
  std::vector<Part> parts_;
  long long before_ = 0, shared_ = 0;
  PlanProgress last_;  // the last report: the constructor's
  std::mutex mutex_;
};

// One stretch that collides planned, with at most `cap` sub-keyframes: the whole-span search first;
// when its plan is not free, the paper's search alone too, and the better plan kept (the
// whole-span search changes which frames the later corrections find free).
PlanResult planStretch(const Character& character, const PlannerBasis& basis, const Clip& clip, std::span<const double> times,
                       const SampleDetection& detected, const Stretch& stretch, int cap, CollisionBackend& backend, const PlannerOptions& options) {
  const Clip part = clipWithin(clip, stretch.from, stretch.to);
  const auto now = [&] {
    const auto mine = stretch.of(std::span(detected.perSample));
    return std::vector<std::vector<LimbPair>>(mine.begin(), mine.end());
  };
  const auto samples = stretch.of(times);
  if (cap <= 0) {  // the clip's limit is spent: the stretch plays as it did
    PlanResult unplanned;
    unplanned.times.assign(samples.begin(), samples.end());
    unplanned.before = unplanned.after = now();
    unplanned.clip = part;
    unplanned.subkeyLimitReached = true;
    return unplanned;
  }
  PlanResult result = Planner(character, basis, backend, options).run(part, times, now(), stretch.first, cap);
  const bool searched = std::any_of(result.corrections.begin(), result.corrections.end(), [](const Correction& c) { return c.inReach; });
  if (result.collisionFree() || !result.fault.empty() || options.spanCandidates == 0 || !searched) return result;
  PlannerOptions paperOnly = options;
  paperOnly.spanCandidates = 0;
  PlanResult other = Planner(character, basis, backend, paperOnly).run(part, times, now(), stretch.first, cap);
  return other.fault.empty() && collisionCount(other.after) < collisionCount(result.after) ? other : result;
}

// The stretches' plans (parts[s] empty: stretch s had nothing to plan) as one, into `result`
// (its before, subkeyLimit set): `after`, the corrections and sub-keyframes stretch by stretch,
// the clip with every stretch's keys; a fault ends it where that stretch's detection stopped.
void mergeStretches(const Clip& clip, std::span<const Stretch> stretches, std::span<const std::optional<PlanResult>> parts, PlanResult& result) {
  result.after = result.before;
  std::vector<const PlanResult*> planned(stretches.size(), nullptr);
  for (size_t s = 0; s < stretches.size(); ++s) {
    if (!parts[s]) continue;
    const PlanResult& r = *parts[s];
    planned[s] = &r;
    std::copy(r.after.begin(), r.after.end(), result.after.begin() + static_cast<std::ptrdiff_t>(stretches[s].first));
    result.corrections.insert(result.corrections.end(), r.corrections.begin(), r.corrections.end());
    result.subkeyTimes.insert(result.subkeyTimes.end(), r.subkeyTimes.begin(), r.subkeyTimes.end());
    result.subkeyLimitReached = result.subkeyLimitReached || r.subkeyLimitReached;
    if (!r.fault.empty()) {
      result.fault = r.fault;
      result.after.resize(stretches[s].first + r.after.size());
      result.subkeyLimitReached = false;
      break;
    }
    if (result.unsolved.empty() && !r.collisionFree())
      result.unsolved = !r.corrections.empty() && !r.corrections.back().inReach ? r.corrections.back().reason : "no correction freed the period";
  }
  result.clip = mergeClips(clip, stretches, planned);
  if (!result.fault.empty()) result.unsolved.clear();
  else if (result.subkeyLimitReached) result.unsolved = "the sub-keyframe limit (" + std::to_string(result.subkeyLimit) + ") was reached";
}

int subkeysFound(const PlanResult& r) {
  return static_cast<int>(std::count_if(r.corrections.begin(), r.corrections.end(), [](const Correction& c) { return c.success; }));
}

}  // namespace

PlanResult plan(const Character& character, const Clip& clip, CollisionBackend& backend, const PlannerOptions& options) {
  PlanResult result;
  result.times = sampleTimes(clip.startTime(), clip.endTime(), options.fps, options.substeps);
  const std::span<const double> times = result.times;
  const SampleDetection detected = detectOn(character, clip, times, backend, options.parallel);
  result.before = detected.perSample;
  result.clip = clip;
  const int spans = std::max(0, static_cast<int>(clip.keyTimes().size()) - 1);
  result.subkeyLimit = options.maxSubkeys > 0 ? options.maxSubkeys : std::clamp(2 * spans, 32, 10000);
  if (!detected.fault.empty()) {  // nothing to plan on: a pose overflows
    result.fault = detected.fault;
    result.after = result.before;
    return result;
  }

  // Every stretch that collides planned with the whole limit, in parallel when asked; then, in
  // time order, one that would take the clip past the limit is planned again with what is left
  // of it (the same plan on any number of threads).
  const PlannerBasis basis(character);
  const std::vector<Stretch> stretches = stretchesOf(character, clip, times, basis);
  ProgressOfStretches progress(options, result.before, stretches);
  std::vector<std::optional<PlanResult>> parts(stretches.size());
  auto planOne = [&](size_t s, int cap, CollisionBackend& b) {
    const Stretch& st = stretches[s];
    if (collisionCount(st.of(std::span<const std::vector<LimbPair>>(result.before))) == 0) return;
    PlannerOptions mine = options;
    mine.progress = progress.of(s);
    parts[s] = planStretch(character, basis, clip, times, detected, st, cap, b, mine);
    progress.finished(s, *parts[s]);
  };
  if (options.parallel && stretches.size() > 1)
    options.parallel(stretches.size(), 1, [&](size_t first, size_t last, CollisionBackend& b) {
      for (size_t s = first; s < last; ++s) planOne(s, result.subkeyLimit, b);
    });
  else
    for (size_t s = 0; s < stretches.size(); ++s) planOne(s, result.subkeyLimit, backend);
  int used = 0;
  for (size_t s = 0; s < stretches.size(); ++s) {
    if (!parts[s]) continue;
    if (subkeysFound(*parts[s]) > result.subkeyLimit - used) {
      PlannerOptions quiet = options;
      quiet.progress = nullptr;
      parts[s] = planStretch(character, basis, clip, times, detected, stretches[s], result.subkeyLimit - used, backend, quiet);
    }
    used += subkeysFound(*parts[s]);
  }

  mergeStretches(clip, stretches, parts, result);
  return result;
}

struct FrameCorrector::Impl {
  Impl(const Character& c, CollisionBackend& backend, const PlannerOptions& o) : options(o), basis(c), planner(c, basis, backend, options) {}
  PlannerOptions options;
  PlannerBasis basis;
  Planner planner;
};

FrameCorrector::FrameCorrector(const Character& character, CollisionBackend& backend, const PlannerOptions& options)
    : impl_(std::make_unique<Impl>(character, backend, options)) {}
FrameCorrector::~FrameCorrector() = default;

bool FrameCorrector::correct(const Clip& clip, double t, const LimbPair& pair, Pose& corrected, Correction& correction,
                             const Context& context) {
  correction.pair = pair;
  correction.time = t;
  correction.frame = static_cast<int>(std::lround((t - clip.startTime()) * impl_->options.fps));
  return impl_->planner.correctFrame(clip, context, t, pair, correction, corrected);
}

}  // namespace untangle
