#include "untangle/collision/policy.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "untangle/collision/backends.h"
#include "untangle/core/detect.h"
#include "untangle/core/random.h"

namespace untangle {

std::string_view policyReasonName(PolicyReason reason) {
  switch (reason) {
    case PolicyReason::Adjacent: return "adjacent";
    case PolicyReason::RestPose: return "rest-pose";
    case PolicyReason::Always: return "always";
    case PolicyReason::AlwaysInClips: return "always-in-clips";
    case PolicyReason::User: return "user";
  }
  return "";
}

bool parsePolicyReason(std::string_view name, PolicyReason& reason) {
  for (PolicyReason r : {PolicyReason::Adjacent, PolicyReason::RestPose, PolicyReason::Always, PolicyReason::AlwaysInClips,
                         PolicyReason::User})
    if (policyReasonName(r) == name) {
      reason = r;
      return true;
    }
  return false;
}

namespace {

// At least `threshold` of `samples`, decided on the integers so that 950 of 1000 is 0.95 exactly.
bool reaches(int hits, int samples, double threshold) {
  return samples > 0 && static_cast<double>(hits) >= std::ceil(threshold * samples - 1e-9);
}

}  // namespace

LearnedPolicy learnPolicy(std::shared_ptr<const CollisionSetup> setup, std::span<const Clip> clips, const PolicyOptions& options) {
  LearnedPolicy out;
  out.options = options;
  const Character& c = setup->character();
  const auto checked = setup->checkedPairs();
  out.checkedByDefault = static_cast<int>(checked.size());
  out.frequencies.reserve(checked.size());
  for (const LimbPair& p : checked) out.frequencies.push_back({p, 0, 0});

  // The poses to test: options.samples random ones, then every key time of every clip. Pose j of
  // the random ones is drawn from its own generator (seeded from the main one in order), so the
  // result does not depend on how the poses are shared among threads.
  struct KeyPose {
    const Clip* clip;
    double time;
  };
  std::vector<uint64_t> seeds;
  std::vector<KeyPose> keys;
  if (!checked.empty()) {
    Random random(options.seed);
    for (int i = 0; i < options.samples; ++i) seeds.push_back(random.next());
    if (options.clips)
      for (const Clip& clip : clips)
        for (double t : clip.keyTimes()) keys.push_back({&clip, t});
  }
  const size_t jobs = seeds.size() + keys.size();
  struct Tally {
    std::vector<int> randomHits, keyHits;
    int randomPoses = 0, keyPoses = 0, randomFaults = 0;
  };
  // One mesh backend per worker (backends.h); the counts are integers, summed in worker order. The
  // workers are the caller's oneTBB arena's threads (a batch's --threads), never more.
  const size_t threads = std::clamp<size_t>(static_cast<size_t>(tbb::this_task_arena::max_concurrency()), 1, std::max<size_t>(1, jobs / 16));
  std::vector<Tally> tallies(threads);
  std::atomic<size_t> next{0};
  auto work = [&](Tally& tally) {
    tally.randomHits.assign(checked.size(), 0);
    tally.keyHits.assign(checked.size(), 0);
    std::unique_ptr<CollisionBackend> backend;  // made on the first pose: a worker may find none left
    std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
    std::vector<LimbPair> pairs;
    Pose pose = Pose::rest(c.skeleton);
    for (size_t j; (j = next.fetch_add(1)) < jobs;) {
      if (!backend) backend = makeMeshBackend(setup);
      const bool isRandom = j < seeds.size();
      double t = 0.0;
      if (isRandom) {
        Random random(seeds[j]);
        pose = randomPose(c, random, options.amplitude);
      } else {
        const KeyPose& k = keys[j - seeds.size()];
        samplePose(*k.clip, c.skeleton, t = k.time, pose);
      }
      computeWorld(c.skeleton, pose, world);
      if (!worldFault(c, world, t).empty()) {  // skipped, not counted
        tally.randomFaults += isRandom;
        continue;
      }
      backend->setPose(world, pose);
      backend->collidingPairs(pairs);
      std::vector<int>& hits = isRandom ? tally.randomHits : tally.keyHits;
      for (const LimbPair& p : pairs) {
        const auto it = std::lower_bound(checked.begin(), checked.end(), p);
        if (it != checked.end() && *it == p) ++hits[static_cast<size_t>(it - checked.begin())];
      }
      ++(isRandom ? tally.randomPoses : tally.keyPoses);
    }
  };
  // Isolated, so that the thread waiting for the loop's end takes none of the caller's other work.
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(size_t{0}, threads, [&](size_t k) { work(tallies[k]); });
  });
  int randomPoses = 0;
  for (const Tally& tally : tallies) {
    for (size_t i = 0; i < checked.size(); ++i) {
      out.frequencies[i].randomHits += tally.randomHits[i];
      out.frequencies[i].keyHits += tally.keyHits[i];
    }
    randomPoses += tally.randomPoses;
    out.keyPoses += tally.keyPoses;
    out.randomFaults += tally.randomFaults;
  }

  // Rule 5's pairs, as the setup decided them.
  const auto limbs = setup->limbs();
  for (size_t i = 0; i < limbs.size(); ++i)
    for (size_t j = i + 1; j < limbs.size(); ++j) {
      const int a = std::min(limbs[i], limbs[j]), b = std::max(limbs[i], limbs[j]);
      const PairReason r = setup->reason(a, b);
      if (r == PairReason::Adjacent) out.disabled.push_back({{a, b}, PolicyReason::Adjacent, -1.0, 0});
      if (r == PairReason::RestPose) out.disabled.push_back({{a, b}, PolicyReason::RestPose, 1.0, 1});
    }

  // The learned rules: random poses first (the stronger evidence: it holds for any motion), then
  // the clips' key poses when there are enough of them.
  std::vector<PolicyPair> learned;
  const bool useKeys = options.clips && out.keyPoses >= options.minKeyPoses;
  for (const PairFrequency& f : out.frequencies) {
    if (reaches(f.randomHits, randomPoses, options.threshold))
      learned.push_back({f.pair, PolicyReason::Always, static_cast<double>(f.randomHits) / randomPoses, randomPoses});
    else if (useKeys && reaches(f.keyHits, out.keyPoses, options.threshold))
      learned.push_back({f.pair, PolicyReason::AlwaysInClips, static_cast<double>(f.keyHits) / out.keyPoses, out.keyPoses});
  }
  const size_t cap = static_cast<size_t>(std::floor(options.maxLearnedShare * out.checkedByDefault + 1e-9));
  if (learned.size() > cap) {
    std::stable_sort(learned.begin(), learned.end(), [](const PolicyPair& x, const PolicyPair& y) { return x.fraction > y.fraction; });
    out.keptByCap = static_cast<int>(learned.size() - cap);
    learned.resize(cap);
  }
  out.disabled.insert(out.disabled.end(), learned.begin(), learned.end());
  std::sort(out.disabled.begin(), out.disabled.end(), [](const PolicyPair& x, const PolicyPair& y) { return x.pair < y.pair; });
  return out;
}

}  // namespace untangle
