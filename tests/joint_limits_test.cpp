#include "untangle/core/joint_limits.h"

#include <gtest/gtest.h>

namespace untangle {
namespace {

const Vec3 X(1, 0, 0), Y(0, 1, 0), Z(0, 0, 1);


TEST(JointLimits, FreeAcceptsEverything) {
  const JointLimits free = JointLimits::free();
  const Quat q = axisAngle(glm::normalize(Vec3(1, 2, 3)), 3.0);
  EXPECT_TRUE(free.contains(q));
  EXPECT_EQ(free.clamp(q), q);
}

TEST(JointLimits, FixedAcceptsOnlyRest) {
  const JointLimits fixed = JointLimits::fixed();
  EXPECT_TRUE(fixed.contains(Quat(1, 0, 0, 0)));
  EXPECT_FALSE(fixed.contains(axisAngle(X, 0.01)));
  EXPECT_LT(angleBetween(fixed.clamp(axisAngle(Y, 1.0)), Quat(1, 0, 0, 0)), 1e-12);
}

TEST(JointLimits, HingeChecksRangeAndLockedAxes) {
  const DofAxis elbow[] = {{Y, 0.0, radians(150)}};
  const JointLimits hinge = JointLimits::dofs(elbow);
  EXPECT_EQ(hinge.dofCount(), 1);
  EXPECT_TRUE(hinge.contains(axisAngle(Y, radians(90))));
  EXPECT_TRUE(hinge.contains(axisAngle(Y, 0.0)));
  EXPECT_FALSE(hinge.contains(axisAngle(Y, radians(-10))));   // bent backwards
  EXPECT_FALSE(hinge.contains(axisAngle(Y, radians(160))));   // past the range
  EXPECT_FALSE(hinge.contains(axisAngle(X, radians(5))));     // a locked axis
  // Clamp: bent backwards → straight; over-bent → 150°; sideways part removed.
  EXPECT_LT(angleBetween(hinge.clamp(axisAngle(Y, radians(-10))), Quat(1, 0, 0, 0)), 1e-12);
  EXPECT_LT(angleBetween(hinge.clamp(axisAngle(Y, radians(160))), axisAngle(Y, radians(150))), 1e-12);
  const Quat mixed = axisAngle(Y, radians(60)) * axisAngle(Z, radians(10));
  EXPECT_LT(angleBetween(hinge.clamp(mixed), axisAngle(Y, radians(60))), 1e-9);
}

TEST(JointLimits, NegativeAxisFlipsTheSense) {
  const DofAxis leftElbow[] = {{-Y, 0.0, radians(150)}};
  const JointLimits hinge = JointLimits::dofs(leftElbow);
  EXPECT_TRUE(hinge.contains(axisAngle(Y, radians(-90))));
  EXPECT_FALSE(hinge.contains(axisAngle(Y, radians(90))));
}

TEST(JointLimits, EulerAnglesRoundTripForAnyAxisOrder) {
  // Three orthogonal axes, given in a left-handed order to exercise the flipped third axis.
  const DofAxis axes[] = {{Z, -kPi, kPi}, {Y, -kPi / 2, kPi / 2}, {X, -kPi, kPi}};
  const JointLimits limits = JointLimits::dofs(axes);
  const std::array<double, 3> a = {0.4, -0.7, 1.1};
  const Quat q = axisAngle(Z, a[0]) * axisAngle(Y, a[1]) * axisAngle(X, a[2]);
  const auto back = limits.angles(q);
  for (size_t i = 0; i < 3; ++i) EXPECT_NEAR(back[i], a[i], 1e-12);
  EXPECT_LT(angleBetween(limits.rotation(back), q), 1e-12);
}

TEST(JointLimits, ThreeDofRangesAndClamp) {
  // Shoulder-like: Z in [−90°, 90°], Y in [−60°, 135°] (beyond 90°: the second Euler solution),
  // X in [−90°, 90°].
  const DofAxis axes[] = {{Z, radians(-90), radians(90)}, {Y, radians(-60), radians(135)},
                          {X, radians(-90), radians(90)}};
  const JointLimits shoulder = JointLimits::dofs(axes);
  EXPECT_TRUE(shoulder.contains(axisAngle(Z, radians(80)) * axisAngle(Y, radians(120))));
  EXPECT_TRUE(shoulder.contains(axisAngle(Y, radians(-50))));
  EXPECT_FALSE(shoulder.contains(axisAngle(Y, radians(-70))));
  EXPECT_FALSE(shoulder.contains(axisAngle(X, radians(100))));
  const Quat clamped = shoulder.clamp(axisAngle(Y, radians(-70)));
  EXPECT_TRUE(shoulder.contains(clamped));
  EXPECT_LT(angleBetween(clamped, axisAngle(Y, radians(-60))), 1e-9);
}

TEST(JointLimits, RandomOffsetsLieWithinLimits) {
  const DofAxis axes[] = {{-X, radians(-30), radians(125)}, {-Z, radians(-30), radians(60)},
                          {Y, radians(-40), radians(45)}};
  const JointLimits hip = JointLimits::dofs(axes);
  Random random(7);
  for (int i = 0; i < 1000; ++i) EXPECT_TRUE(hip.contains(hip.random(random), 1e-9));
  // Free joints give unit quaternions.
  const Quat q = JointLimits::free().random(random);
  EXPECT_NEAR(glm::length(q), 1.0, 1e-12);
}

TEST(JointLimits, AxesWithinTheToleranceAreAccepted) {
  // The one tolerance io checks limits files against (and then orthonormalizes): axes that far off
  // are what dofs() accepts (it asserted 1e-9 while io accepted 1e-6), and the angles it reads are
  // off by about as much, within contains()' default slack.
  static_assert(kAxisTolerance == 1e-6);
  const double e = 0.5 * kAxisTolerance;
  const DofAxis axes[] = {{glm::normalize(Vec3(1, e, 0)), -kPi, kPi}, {Y, -kPi / 2, kPi / 2}, {Z, -kPi, kPi}};
  const JointLimits limits = JointLimits::dofs(axes);
  const Quat q = axisAngle(X, 0.3) * axisAngle(Y, -0.2) * axisAngle(Z, 0.1);
  const auto a = limits.angles(q);
  EXPECT_NEAR(a[0], 0.3, 4 * kAxisTolerance);
  EXPECT_NEAR(a[1], -0.2, 4 * kAxisTolerance);
  EXPECT_NEAR(a[2], 0.1, 4 * kAxisTolerance);
  EXPECT_TRUE(limits.contains(q));
}

}  // namespace
}  // namespace untangle
