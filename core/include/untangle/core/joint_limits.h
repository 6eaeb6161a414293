// Joint degrees of freedom and limits (paper section 3: "rotational joints each of them having up
// to three degrees of freedom and being limited to produce only believable postures").
#pragma once

#include <array>
#include <span>

#include "untangle/core/math.h"
#include "untangle/core/random.h"

namespace untangle {

/// How far the DOF axes of a joint may be from unit length and from mutually orthogonal
/// (|length − 1| ≤ kAxisTolerance, |a·b| ≤ kAxisTolerance): JointLimits::dofs asserts it, and
/// limits read from files are checked against it (then orthonormalized). An axis that far off
/// moves the Euler angles by about that many radians, within contains()' default slack.
inline constexpr double kAxisTolerance = 1e-6;

/// One rotational degree of freedom: an axis in the joint frame and its range in radians.
struct DofAxis {
  Vec3 axis{1.0, 0.0, 0.0};  ///< unit vector in the joint frame (the node's rest frame)
  double min = -kPi;
  double max = kPi;
};

/// The degrees of freedom of one joint. The joint's offset rotation from rest,
/// offset = rest.rotation⁻¹ · local.rotation, is read as Euler angles about the DOF axes in order
/// (offset = R(axis0, θ0) · R(axis1, θ1) · R(axis2, θ2)); the missing axes of a joint with fewer
/// than 3 DOF complete the frame and must have angle 0. Axes must be mutually orthogonal.
///
/// A joint without limits (`free()`) accepts every rotation; a joint with 0 DOF is fixed at rest.
class JointLimits {
 public:
  /// Every rotation allowed (the default: glTF files carry no limits).
  static JointLimits free() { return JointLimits(); }
  /// Only the rest rotation allowed.
  static JointLimits fixed();
  /// 1 to 3 degrees of freedom with ranges (asserted: 1..3 orthogonal unit axes within
  /// kAxisTolerance, min ≤ max).
  static JointLimits dofs(std::span<const DofAxis> axes);

  bool isFree() const { return free_; }
  int dofCount() const { return free_ ? 3 : dofCount_; }
  std::span<const DofAxis> axes() const { return {axes_.data(), static_cast<size_t>(dofCount_)}; }

  /// Euler angles (radians) of `offset` about the three frame axes; entries past dofCount() are
  /// the angles about the completing axes (0 for an allowed rotation).
  std::array<double, 3> angles(const Quat& offset) const;
  /// The offset rotation for `angles` (inverse of `angles()` away from gimbal lock).
  Quat rotation(const std::array<double, 3>& angles) const;

  /// True when `offset` lies within the limits (angles within ranges and locked angles zero, with
  /// `tolerance` radians of slack).
  bool contains(const Quat& offset, double tolerance = 1e-6) const;
  /// The nearest allowed rotation in angle space: each DOF angle clamped to its range, locked
  /// angles set to zero. Free joints return `offset` unchanged.
  Quat clamp(const Quat& offset) const;
  /// An offset with each DOF angle uniform in its range (free joints: a uniformly random rotation).
  Quat random(Random& random) const;

 private:
  bool free_ = true;
  int dofCount_ = 0;
  std::array<DofAxis, 3> axes_{};
  Mat3 frame_{1.0};       // columns: the three axes, right-handed (the third maybe flipped)
  double thirdSign_ = 1;  // −1 when the third given axis is the negated right-handed completion
};

}  // namespace untangle
