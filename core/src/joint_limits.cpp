#include "untangle/core/joint_limits.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace untangle {
namespace {

double wrapAngle(double a) {
  a = std::remainder(a, 2.0 * kPi);  // in [−π, π]
  return a <= -kPi ? a + 2.0 * kPi : a;
}

// Euler angles of R = Rx(a)·Ry(b)·Rz(c) (GLM indexing m[column][row]).
std::array<double, 3> eulerXyz(const Mat3& m) {
  const double sb = std::clamp(m[2][0], -1.0, 1.0);
  const double b = std::asin(sb);
  if (std::sqrt(m[2][1] * m[2][1] + m[2][2] * m[2][2]) < 1e-12) {
    // Gimbal lock (b = ±90°): only a ± c is defined; put it all into a.
    return {std::atan2(m[1][2], m[1][1]), b, 0.0};
  }
  return {std::atan2(-m[2][1], m[2][2]), b, std::atan2(-m[1][0], m[0][0])};
}

// How far `angles` lie outside the box of `limits` (0 inside), squared radians.
double excess(const JointLimits& limits, const std::array<double, 3>& angles) {
  double e = 0.0;
  for (int i = 0; i < 3; ++i) {
    double d = angles[static_cast<size_t>(i)];
    if (i < limits.dofCount()) {
      const DofAxis& axis = limits.axes()[static_cast<size_t>(i)];
      d = d < axis.min ? axis.min - d : (d > axis.max ? d - axis.max : 0.0);
    }
    e += d * d;
  }
  return e;
}

std::array<double, 3> clampAngles(const JointLimits& limits, std::array<double, 3> angles) {
  for (int i = 0; i < 3; ++i) {
    double& a = angles[static_cast<size_t>(i)];
    if (i < limits.dofCount()) {
      const DofAxis& axis = limits.axes()[static_cast<size_t>(i)];
      a = std::clamp(a, axis.min, axis.max);
    } else {
      a = 0.0;
    }
  }
  return angles;
}

// The two Euler solutions of one rotation: (a, b, c) and (a + π, π − b, c + π).
std::array<std::array<double, 3>, 2> bothSolutions(const std::array<double, 3>& s) {
  return {s, {wrapAngle(s[0] + kPi), wrapAngle(kPi - s[1]), wrapAngle(s[2] + kPi)}};
}

}  // namespace

JointLimits JointLimits::fixed() {
  JointLimits limits;
  limits.free_ = false;
  limits.dofCount_ = 0;
  return limits;
}

JointLimits JointLimits::dofs(std::span<const DofAxis> axes) {
  assert(!axes.empty() && axes.size() <= 3);
  JointLimits limits;
  limits.free_ = false;
  limits.dofCount_ = static_cast<int>(axes.size());
  for (size_t i = 0; i < axes.size(); ++i) {
    assert(std::abs(glm::length(axes[i].axis) - 1.0) <= kAxisTolerance && axes[i].min <= axes[i].max);
    for (size_t j = 0; j < i; ++j) assert(std::abs(glm::dot(axes[i].axis, axes[j].axis)) <= kAxisTolerance);
    limits.axes_[i] = axes[i];
  }
  const Vec3 a0 = axes[0].axis;
  const Vec3 a1 = axes.size() > 1 ? axes[1].axis : anyPerpendicular(a0);
  const Vec3 a2 = glm::cross(a0, a1);
  if (axes.size() == 3) limits.thirdSign_ = glm::dot(a2, axes[2].axis) > 0.0 ? 1.0 : -1.0;
  limits.frame_ = Mat3(a0, a1, a2);
  return limits;
}

std::array<double, 3> JointLimits::angles(const Quat& offset) const {
  const Mat3 inFrame = glm::transpose(frame_) * glm::mat3_cast(offset) * frame_;
  std::array<double, 3> a = eulerXyz(inFrame);
  a[2] *= thirdSign_;
  return a;
}

Quat JointLimits::rotation(const std::array<double, 3>& a) const {
  return axisAngle(frame_[0], a[0]) * axisAngle(frame_[1], a[1]) *
         axisAngle(frame_[2], thirdSign_ * a[2]);
}

bool JointLimits::contains(const Quat& offset, double tolerance) const {
  if (free_) return true;
  for (const auto& s : bothSolutions(angles(offset))) {
    bool inside = true;
    for (int i = 0; i < 3 && inside; ++i) {
      const double a = s[static_cast<size_t>(i)];
      if (i < dofCount_) {
        const DofAxis& axis = axes_[static_cast<size_t>(i)];
        inside = a >= axis.min - tolerance && a <= axis.max + tolerance;
      } else {
        inside = std::abs(a) <= tolerance;
      }
    }
    if (inside) return true;
  }
  return false;
}

Quat JointLimits::clamp(const Quat& offset) const {
  if (free_) return offset;
  const auto solutions = bothSolutions(angles(offset));
  const auto& best =
      excess(*this, solutions[0]) <= excess(*this, solutions[1]) ? solutions[0] : solutions[1];
  Quat q = rotation(clampAngles(*this, best));
  // Keep the hemisphere of the input so that callers interpolating from it take the short way.
  return glm::dot(q, offset) < 0.0 ? -q : q;
}

Quat JointLimits::random(Random& random) const {
  if (free_) {
    // Shoemake's uniform random rotation.
    const double u1 = random.uniform(), u2 = random.uniform(0.0, 2 * kPi),
               u3 = random.uniform(0.0, 2 * kPi);
    const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
    return Quat(b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3));
  }
  std::array<double, 3> a{0.0, 0.0, 0.0};
  for (int i = 0; i < dofCount_; ++i) {
    const DofAxis& axis = axes_[static_cast<size_t>(i)];
    a[static_cast<size_t>(i)] = random.uniform(axis.min, axis.max);
  }
  return rotation(a);
}

}  // namespace untangle
