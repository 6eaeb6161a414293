#include "untangle/io/report.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

namespace untangle::io {
namespace {

using json = nlohmann::ordered_json;

std::string text(const json& j) { return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n"; }

// A pair's names in alphabetical order (as the scenarios' checker prints them).
json pairJson(const std::vector<std::string>& names, const LimbPair& p) {
  const std::string& a = names[static_cast<size_t>(p.a)];
  const std::string& b = names[static_cast<size_t>(p.b)];
  return a <= b ? json{a, b} : json{b, a};
}

json collisionsJson(const Character& c, std::span<const double> times, std::span<const std::vector<LimbPair>> perSample, int substeps) {
  const LimbTree tree = c.limbTree();
  const std::vector<std::string> names = c.limbNames();
  long long collisions = 0, colliding = 0;
  json samples = json::array();
  for (size_t s = 0; s < perSample.size(); ++s) {
    if (perSample[s].empty()) continue;
    ++colliding;
    collisions += static_cast<long long>(perSample[s].size());
    json pairs = json::array();
    for (const LimbPair& p : perSample[s]) {
      json members = json::array();  // named by their last limb
      for (const auto& member : tree.members())
        if (LimbTree::positionInMember(member, p.a) >= 0 || LimbTree::positionInMember(member, p.b) >= 0)
          members.push_back(names[static_cast<size_t>(member.back())]);
      pairs.push_back({{"limbs", pairJson(names, p)}, {"members", members}});
    }
    samples.push_back({{"sample", s}, {"frame", static_cast<double>(s) / substeps}, {"time", times[s]}, {"pairs", pairs}});
  }
  json periods = json::array();
  for (const IntersectionPeriod& p : intersectionPeriods(perSample))
    periods.push_back({{"limbs", pairJson(names, p.pair)}, {"from", times[static_cast<size_t>(p.first)]},
                       {"to", times[static_cast<size_t>(p.last)]}, {"samples", p.length()}});
  return {{"samples", perSample.size()}, {"colliding_samples", colliding}, {"collisions", collisions},
          {"periods", periods}, {"colliding", samples}};
}

json detectionJson(const DetectionInfo& d) {
  return {{"fps", d.fps}, {"substeps", d.substeps}, {"backend", d.backend}, {"skin", d.skin}, {"ignored", d.ignored},
          {"policy", d.policy.empty() ? nlohmann::json() : nlohmann::json(d.policy)}};
}

json correctionJson(const Character& c, const Correction& k) {
  const LimbTree tree = c.limbTree();
  const std::vector<std::string> names = c.limbNames();
  json fixed = json::array(), changed = json::array();
  for (int f : k.fixedLimbs) fixed.push_back(names[static_cast<size_t>(f)]);
  const std::vector<std::string> joints = c.jointNames();
  for (int j : k.changedJoints) changed.push_back(joints[static_cast<size_t>(j)]);
  const json member = k.member < 0 ? json() : json(names[static_cast<size_t>(tree.members()[static_cast<size_t>(k.member)].back())]);
  return {{"time", k.inReach ? json(k.time) : json()},
          {"frame", k.inReach ? json(k.frame) : json()},
          {"period", {{"limbs", pairJson(names, k.pair)}, {"from", k.periodFrom}, {"to", k.periodTo}}},
          {"member", member},
          {"starting_limb", k.startLimb < 0 ? json() : json(names[static_cast<size_t>(k.startLimb)])},
          {"fixed_limbs", fixed},
          {"candidates_tried", k.candidatesTried},
          {"changed_joints", changed},
          {"result", k.removed                ? "removed by simplification"
                     : k.movedTo >= 0.0       ? "sub-keyframe, moved by simplification"
                     : k.success              ? "sub-keyframe"
                     : k.inReach              ? "failed"
                                              : "no frame in reach"},
          {"moved_to", k.movedTo >= 0.0 && !k.removed ? json(k.movedTo) : json()},
          {"reason", k.reason.empty() ? json() : json(k.reason)}};
}

}  // namespace

std::string checkReport(const std::string& file, const Character& character, const Clip* clip, const DetectionInfo& detection,
                        std::span<const double> times, std::span<const std::vector<LimbPair>> perSample) {
  json report = {{"file", file}, {"animation", clip ? json(clip->name) : json()}};
  report.update(detectionJson(detection));
  report.update(collisionsJson(character, times, perSample, detection.substeps));
  return text(report);
}

json figuresJson(const MotionFigures& f) { return {{"keys", f.keys}, {"effort", f.effort}, {"peak_accel", f.peakAccel}}; }

// The `motion` object both reports share: the figures of `before` and of `after`, with after's
// deviation from before.
json motionJson(const Skeleton& s, const Clip& before, const Clip& after, double fps, int substeps) {
  const MotionFigures a = motionFigures(s, before, fps, substeps), b = motionFigures(s, after, fps, substeps, &before);
  return {{"before", figuresJson(a)}, {"after", figuresJson(b)}, {"deviation_max_deg", b.deviationMaxDeg},
          {"deviation_mean_deg", b.deviationMeanDeg}};
}

std::string solveReport(const Character& c, const Clip& plain, const PlanResult& r, const SolveReportInfo& info) {
  json options = {{"animation", plain.name}};
  options.update(detectionJson(info.detection));
  options["interpolation"] = info.interpolation;
  options["max_subkeys"] = info.maxSubkeys;
  options["limits"] = info.limits.empty() ? "as the file gives (joints without limits: free within max_free_turn_deg)" : info.limits;
  options["max_free_turn_deg"] = info.maxFreeTurnDeg;
  json corrections = json::array();
  for (const Correction& k : r.corrections) corrections.push_back(correctionJson(c, k));
  json subkeys = json::array();
  const double fps = info.detection.fps;
  for (double t : r.subkeyTimes) subkeys.push_back({{"time", t}, {"frame", std::lround((t - r.times.front()) * fps)}});
  json motion = motionJson(c.skeleton, plain, r.clip, fps, info.detection.substeps);
  motion["subkeys"] = r.subkeyTimes.size();
  motion["max_joint_displacement_m"] = deviation(c, plain, r.clip, r.times).maxDisplacement;
  const json report = {
      {"input", info.input}, {"output", info.output}, {"options", options},
      {"before", collisionsJson(c, r.times, r.before, info.detection.substeps)},
      {"corrections", corrections},
      {"subkeyframes", subkeys},
      {"after", collisionsJson(c, r.times, r.after, info.detection.substeps)},
      {"collision_free", r.collisionFree()},
      {"unsolved", r.unsolved.empty() ? json() : json(r.unsolved)},
      {"motion", motion},
      {"timings", {{"plan_ms", info.planMs}, {"total_ms", info.totalMs}}}};
  return text(report);
}

std::string repairReport(const Character& c, const Clip& original, const RepairResult& r, const RepairReportInfo& info) {
  const std::vector<std::string> names = c.limbNames();
  json options = {{"animation", original.name}};
  options.update(detectionJson(info.detection));
  const std::vector<std::string> jointNames = c.jointNames();
  json windows = json::array();
  for (const RepairWindow& w : r.windows) {
    json joints = json::array();
    for (int j : w.joints) joints.push_back(jointNames[static_cast<size_t>(j)]);
    windows.push_back({{"limbs", pairJson(names, w.pair)}, {"period", {w.periodFrom, w.periodTo}}, {"window", {w.from, w.to}},
                       {"corrected_at", w.frameTime}, {"joints", joints}, {"max_turn_deg", w.maxAngleDeg},
                       {"loop", w.loop > 0.0 ? json(w.loop) : json()}});
  }
  json failed = json::array();
  for (const Correction& k : r.failed) failed.push_back(correctionJson(c, k));
  json unfreed = json::array();
  for (const RepairResult::Unfreed& u : r.unfreed)
    unfreed.push_back({{"limbs", pairJson(names, u.pair)},
                       {"from", u.periodFrom},
                       {"to", u.periodTo},
                       {"frame_time", u.frameTime},
                       {"freed_within_deg", u.freedWithinDeg > 0.0 ? json(u.freedWithinDeg) : json()},
                       {"searched_deg", u.searchedDeg > 0.0 ? json(u.searchedDeg) : json()},
                       {"reason", u.reason}});
  const json report = {
      {"input", info.input}, {"output", info.output}, {"options", options},
      {"before", collisionsJson(c, r.times, r.before, info.detection.substeps)},
      {"windows", windows},
      {"failed", failed},
      {"unfreed", unfreed},
      {"after", collisionsJson(c, r.times, r.after, info.detection.substeps)},
      {"collision_free", r.collisionFree()},
      {"motion", motionJson(c.skeleton, original, r.clip, info.detection.fps, info.detection.substeps)},
      {"timings", {{"total_ms", info.ms}}}};
  return text(report);
}

}  // namespace untangle::io
