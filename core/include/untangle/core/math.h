// Math types of untangle: GLM in double precision.
//
// Kinematics run in double so that the poses we test are the poses an exact (double precision)
// checker computes from the same file; geometry that crosses into Embree is converted to float
// at that boundary only. Units: metres, seconds, radians.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace untangle {

using Vec3 = glm::dvec3;
using Vec4 = glm::dvec4;
using Quat = glm::dquat;  // GLM's constructor order is (w, x, y, z); glTF stores (x, y, z, w)
using Mat3 = glm::dmat3;
using Mat4 = glm::dmat4;  // column-major: m[column][row]

constexpr double kPi = 3.14159265358979323846;

constexpr double degrees(double radians) { return radians * (180.0 / kPi); }
constexpr double radians(double degrees) { return degrees * (kPi / 180.0); }

/// A quaternion from glTF's component order (x, y, z, w).
inline Quat quatFromXyzw(double x, double y, double z, double w) { return Quat(w, x, y, z); }

/// Local transform of a node: translation, rotation (unit quaternion), scale. The matrix is T·R·S.
struct Transform {
  Vec3 translation{0.0};
  Quat rotation{1.0, 0.0, 0.0, 0.0};
  Vec3 scale{1.0};

  Mat4 matrix() const;
};

/// T·R·S as one matrix, written out so that no intermediate matrix products are formed.
inline Mat4 Transform::matrix() const {
  const Mat3 r = glm::mat3_cast(rotation);
  Mat4 m(1.0);
  for (int c = 0; c < 3; ++c) m[c] = Vec4(r[c] * scale[c], 0.0);
  m[3] = Vec4(translation, 1.0);
  return m;
}

/// Rotation by `angle` radians about the unit vector `axis` (right-hand rule).
inline Quat axisAngle(const Vec3& axis, double angle) { return glm::angleAxis(angle, axis); }

/// Transforms a point by an affine matrix.
inline Vec3 transformPoint(const Mat4& m, const Vec3& p) { return Vec3(m * Vec4(p, 1.0)); }

}  // namespace untangle
