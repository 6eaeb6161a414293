// Interpolation against the formulas of the glTF 2.0 specification, Appendix C, with expected
// values derived by hand in the comments.
#include "untangle/core/clip.h"

#include <cmath>
#include <tuple>

#include <gtest/gtest.h>

namespace untangle {
namespace {

Track track(TrackPath path, Interpolation mode, std::vector<double> times, std::vector<double> values) {
  Track t;
  t.node = 0;
  t.path = path;
  t.interpolation = mode;
  t.components = componentCount(path);
  t.times = std::move(times);
  t.values = std::move(values);
  return t;
}

std::vector<double> at(const Track& t, double time) {
  std::vector<double> out(static_cast<size_t>(t.components));
  sampleTrack(t, time, out);
  return out;
}

void expectValues(const std::vector<double>& got, const std::vector<double>& want, double tol = 1e-12) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], tol) << "component " << i;
}

TEST(Sampling, LinearTranslationWithNonUniformKeys) {
  const Track t = track(TrackPath::Translation, Interpolation::Linear, {0, 1, 3}, {0, 0, 0, 1, 2, 3, 3, 2, 1});
  expectValues(at(t, 0.25), {0.25, 0.5, 0.75});
  expectValues(at(t, 1.0), {1, 2, 3});
  expectValues(at(t, 2.0), {2, 2, 2});  // s = (2 − 1) / (3 − 1) = 0.5
  expectValues(at(t, 2.5), {2.5, 2, 1.5});
}

TEST(Sampling, BeforeFirstAndAfterLastKeyHoldTheEndValues) {
  const Track t = track(TrackPath::Scale, Interpolation::Linear, {0.5, 1.5}, {1, 1, 1, 2, 4, 8});
  expectValues(at(t, -3.0), {1, 1, 1});
  expectValues(at(t, 0.5), {1, 1, 1});
  expectValues(at(t, 1.5), {2, 4, 8});
  expectValues(at(t, 99.0), {2, 4, 8});
}

TEST(Sampling, StepHoldsTheLastKeyAtOrBeforeT) {
  const Track t = track(TrackPath::Translation, Interpolation::Step, {0, 1, 3}, {0, 0, 0, 1, 2, 3, 3, 2, 1});
  expectValues(at(t, 0.999), {0, 0, 0});
  expectValues(at(t, 1.0), {1, 2, 3});
  expectValues(at(t, 2.999), {1, 2, 3});
  expectValues(at(t, 3.0), {3, 2, 1});
}

TEST(Sampling, SlerpTakesTheShortestArcAcrossHemispheres) {
  // Key 1 is 90° about Z stored with negative w: −(0, 0, sin 45°, cos 45°). The short way from
  // identity is +90° about Z, so at s the result is (s · 90°) about Z with positive w.
  const double h = std::sqrt(0.5);
  const Track t = track(TrackPath::Rotation, Interpolation::Linear, {0, 2}, {0, 0, 0, 1, 0, 0, -h, -h});
  const double a = radians(11.25);  // t = 0.5 → s = 0.25 → 22.5° → half angle 11.25°
  expectValues(at(t, 0.5), {0, 0, std::sin(a), std::cos(a)});
  expectValues(at(t, 1.0), {0, 0, std::sin(radians(22.5)), std::cos(radians(22.5))});
}

TEST(Sampling, NlerpLerpsTheShortestArcThenNormalizes) {
  // Identity to 90° about Z stored with negative w, as above. At s = 0.25 the lerp of the short
  // way's keys is (0, 0, 0.25 h, 0.75 + 0.25 h), normalized: its angle is 2·atan(0.25 h / (0.75 +
  // 0.25 h)) = 2·atan(h / (3 + h)) ≈ 21.6° rather than the slerp's 22.5°; at s = 0.5 both give 45°.
  const double h = std::sqrt(0.5);
  const Track t = track(TrackPath::Rotation, Interpolation::Linear, {0, 2}, {0, 0, 0, 1, 0, 0, -h, -h});
  std::vector<double> q(4);
  sampleTrack(t, 0.5, q, RotationBlend::Nlerp);
  const double a = std::atan(h / (3.0 + h));
  expectValues(q, {0, 0, std::sin(a), std::cos(a)});
  sampleTrack(t, 1.0, q, RotationBlend::Nlerp);
  expectValues(q, at(t, 1.0));
  const Track step = track(TrackPath::Rotation, Interpolation::Step, {0, 2}, {0, 0, 0, 1, 0, 0, -h, -h});
  sampleTrack(step, 0.5, q, RotationBlend::Nlerp);  // only LINEAR rotations are blended otherwise
  expectValues(q, {0, 0, 0, 1});
}

TEST(Sampling, RotationKeysAreNormalizedBeforeUse) {
  const double k = std::sqrt(1.0005);  // some files store |q|² = 1.0005
  const Track t = track(TrackPath::Rotation, Interpolation::Step, {0}, {0, 0, 0, k});
  expectValues(at(t, 0.0), {0, 0, 0, 1});
}

TEST(Sampling, CubicSplineHermiteByHand) {
  // td = 2. v0 = (0, 1, 0), out-tangent b0 = (1, 0, 0); v1 = (1, 3, 0), in-tangent a1 = (2, 0, 0).
  // s = 0.5: h00 = 0.5, h10 = td·0.125 = 0.25, h01 = 0.5, h11 = td·(−0.125) = −0.25
  //   x = 0.25·1 + 0.5·1 − 0.25·2 = 0.25, y = 0.5·1 + 0.5·3 = 2
  // s = 0.25: h00 = 0.84375, h10 = 0.28125, h01 = 0.15625, h11 = −0.09375
  //   x = 0.28125 + 0.15625 − 0.1875 = 0.25, y = 0.84375 + 0.46875 = 1.3125
  Track t = track(TrackPath::Translation, Interpolation::CubicSpline, {0, 2}, {0, 1, 0, 1, 3, 0});
  t.inTangents = {9, 9, 9, 2, 0, 0};   // key 0's in-tangent is never used
  t.outTangents = {1, 0, 0, 7, 7, 7};  // key 1's out-tangent is never used
  expectValues(at(t, 1.0), {0.25, 2.0, 0.0});
  expectValues(at(t, 0.5), {0.25, 1.3125, 0.0});
  expectValues(at(t, 2.0), {1, 3, 0});
}

TEST(Sampling, CubicSplineUsesTheSegmentsOwnDuration) {
  // Second segment [1, 3]: td = 2, v1 = 1, b1 = 0.5, v2 = 2, a2 = 0 (x only).
  // t = 2 → s = 0.5: 0.5·1 + 0.25·0.5 + 0.5·2 = 1.625.
  Track t = track(TrackPath::Translation, Interpolation::CubicSpline, {0, 1, 3}, {0, 0, 0, 1, 0, 0, 2, 0, 0});
  t.inTangents = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  t.outTangents = {0, 0, 0, 0.5, 0, 0, 0, 0, 0};
  expectValues(at(t, 2.0), {1.625, 0, 0});
}

TEST(Sampling, CubicSplineRotationIsNormalized) {
  const double h = std::sqrt(0.5);
  Track t = track(TrackPath::Rotation, Interpolation::CubicSpline, {0, 1}, {0, 0, 0, 1, 0, 0, h, h});
  t.inTangents.assign(8, 0.0);
  t.outTangents.assign(8, 0.0);
  // Zero tangents, s = 0.5: h00 = h01 = 0.5 → (0, 0, h/2, (1 + h)/2), then normalized.
  const double n = std::sqrt(h * h / 4 + (1 + h) * (1 + h) / 4);
  expectValues(at(t, 0.5), {0, 0, h / 2 / n, (1 + h) / 2 / n});
}

TEST(CatmullRom, NonUniformTangents) {
  Track t = track(TrackPath::Translation, Interpolation::Linear, {0, 1, 3}, {0, 0, 0, 1, 0, 0, 5, 0, 0});
  std::vector<double> tangent(3);
  catmullRomTangent(t, 0, tangent);
  EXPECT_DOUBLE_EQ(tangent[0], 1.0);  // (1 − 0) / (1 − 0)
  catmullRomTangent(t, 1, tangent);
  EXPECT_DOUBLE_EQ(tangent[0], 5.0 / 3.0);  // (5 − 0) / (3 − 0)
  catmullRomTangent(t, 2, tangent);
  EXPECT_DOUBLE_EQ(tangent[0], 2.0);  // (5 − 1) / (3 − 1)
  makeCatmullRom(t);
  EXPECT_EQ(t.interpolation, Interpolation::CubicSpline);
  EXPECT_EQ(t.inTangents, t.outTangents);
  EXPECT_DOUBLE_EQ(t.inTangents[3], 5.0 / 3.0);
  expectValues(at(t, 1.0), {1, 0, 0});  // keys are still hit exactly
}

TEST(CatmullRom, RotationNeighboursOnTheKeysHemisphere) {
  // Key 2 = −key 0; as rotations they are equal, so the tangent at key 1 is 0.
  Track t = track(TrackPath::Rotation, Interpolation::Linear, {0, 1, 2}, {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -1});
  std::vector<double> tangent(4);
  catmullRomTangent(t, 1, tangent);
  expectValues(tangent, {0, 0, 0, 0});
}

TEST(InsertKey, LinearTrackKeepsItsKeys) {
  Track t = track(TrackPath::Translation, Interpolation::Linear, {0, 2}, {0, 0, 0, 2, 0, 0});
  const std::vector<double> v = {5, 0, 0};
  EXPECT_EQ(insertKey(t, 1.0, v), 1);
  EXPECT_EQ(t.times, (std::vector<double>{0, 1, 2}));
  expectValues(at(t, 0.5), {2.5, 0, 0});
  expectValues(at(t, 2.0), {2, 0, 0});
}

TEST(InsertKey, CubicTrackLeavesExistingTangentsAlone) {
  Track t = track(TrackPath::Translation, Interpolation::CubicSpline, {0, 1, 3}, {0, 0, 0, 1, 0, 0, 5, 0, 0});
  t.inTangents = {1, 1, 1, 2, 2, 2, 3, 3, 3};
  t.outTangents = {4, 4, 4, 5, 5, 5, 6, 6, 6};
  const std::vector<double> v = {3, 0, 0};
  EXPECT_EQ(insertKey(t, 2.0, v), 2);
  EXPECT_EQ(t.inTangents, (std::vector<double>{1, 1, 1, 2, 2, 2, 2, 0, 0, 3, 3, 3}));
  // New key's tangent: Catmull-Rom from its neighbours (5 − 1) / (3 − 1) = 2 in x, 0 elsewhere.
  EXPECT_EQ(t.outTangents, (std::vector<double>{4, 4, 4, 5, 5, 5, 2, 0, 0, 6, 6, 6}));
}

// splitTrack keeps the curve: a translation's cubic exactly, a rotation's (unit keys) to second
// order, a linear slerp exactly; sampled densely on both sides of the new key.
TEST(SplitTrack, KeepsTheCurveItSplits) {
  Track cubic = track(TrackPath::Translation, Interpolation::CubicSpline, {0, 1, 3}, {0, 0, 0, 1, 2, 0, 5, 0, -1});
  cubic.inTangents = {1, 1, 1, 2, -2, 2, 3, 3, 3};
  cubic.outTangents = {4, 4, 4, 5, 5, -5, 6, 6, 6};
  Track rotation = track(TrackPath::Rotation, Interpolation::CubicSpline, {0, 1, 2}, {0, 0, 0, 1, 0, 0.3826834, 0, 0.9238795, 0.5, 0, 0, 0.8660254});
  makeCatmullRom(rotation);
  Track slerp = track(TrackPath::Rotation, Interpolation::Linear, {0, 2}, {0, 0, 0, 1, 0, 0.7071068, 0, 0.7071068});
  for (auto [original, t, tolerance] : {std::tuple{&cubic, 1.7, 1e-12}, std::tuple{&rotation, 0.6, 1e-3}, std::tuple{&slerp, 0.5, 1e-7}}) {
    Track split = *original;
    splitTrack(split, t);
    ASSERT_EQ(split.keyCount(), original->keyCount() + 1);
    for (double u = 0.0; u <= original->times.back(); u += 0.01) expectValues(at(split, u), at(*original, u), tolerance);
  }
}

TEST(InsertKey, RotationGoesOnThePreviousKeysHemisphere) {
  Track t = track(TrackPath::Rotation, Interpolation::Linear, {0, 2}, {0, 0, 0, 1, 0, 0, 0, 1});
  const std::vector<double> q = {0, 0, -0.6, -0.8};
  insertKey(t, 1.0, q);
  expectValues({t.values.begin() + 4, t.values.begin() + 8}, {0, 0, 0.6, 0.8});
}

TEST(SampleTimes, GridIncludesTheExactEnd) {
  auto times = sampleTimes(0.0, 1.0, 24);
  ASSERT_EQ(times.size(), 25u);
  EXPECT_EQ(times.back(), 1.0);
  EXPECT_EQ(times[12], 0.5);
  // CesiumMan: t0 = float(1/24), end 2 at 30 fps: (2 − t0)·30 = 58.75 → 59 grid times + the end.
  const double t0 = static_cast<double>(1.0f / 24.0f);
  times = sampleTimes(t0, 2.0, 30);
  ASSERT_EQ(times.size(), 60u);
  EXPECT_EQ(times[59], 2.0);
  EXPECT_EQ(times[58], t0 + 58.0 / 30.0);  // computed from i, no accumulated drift
  EXPECT_EQ(sampleTimes(0.0, 0.5, 30, 4).size(), 61u);
  EXPECT_EQ(sampleTimes(0.25, 0.25, 30).size(), 1u);
  // (0.7 − 0.3)·10 = 3.9999999999999996: the grid still reaches the end, and holds it once.
  times = sampleTimes(0.3, 0.7, 10);
  ASSERT_EQ(times.size(), 5u);
  EXPECT_EQ(times[3], 0.3 + 3.0 / 10.0);
  EXPECT_EQ(times.back(), 0.7);
  // A key at float(0.4) lies 6e-9 s past the grid's 0.4 at 30 fps: it is the grid's last frame
  // (13 frames), not one more sample beside it; so at 10.3 s (float: 1.9e-7 s past).
  for (const float end : {0.4f, 10.3f}) {
    times = sampleTimes(0.0, end, 30);
    ASSERT_EQ(times.size(), static_cast<size_t>(std::lround(end * 30.0)) + 1) << end;
    EXPECT_EQ(times.back(), static_cast<double>(end));
    EXPECT_GT(times.back() - times[times.size() - 2], 0.9 / 30.0);
  }
}

TEST(SamplePose, TracksOverrideRestAndOthersKeepIt) {
  std::vector<Node> nodes(2);
  nodes[0].name = "a";
  nodes[1] = {"b", 0, {{1, 2, 3}}, {}};
  const Skeleton s(std::move(nodes));
  Clip clip;
  clip.tracks.push_back(track(TrackPath::Translation, Interpolation::Linear, {1, 2}, {0, 0, 0, 0, 4, 0}));
  clip.tracks.back().node = 1;
  EXPECT_EQ(clip.startTime(), 1.0);
  EXPECT_EQ(clip.endTime(), 2.0);
  EXPECT_EQ(clip.findTrack(1, TrackPath::Translation), 0);
  EXPECT_EQ(clip.findTrack(0, TrackPath::Translation), -1);
  Pose pose;
  samplePose(clip, s, 1.5, pose);
  EXPECT_EQ(pose.translations[1], Vec3(0, 2, 0));
  EXPECT_EQ(pose.translations[0], Vec3(0, 0, 0));
  EXPECT_EQ(pose.rotations[1], Quat(1, 0, 0, 0));
}

}  // namespace
}  // namespace untangle
